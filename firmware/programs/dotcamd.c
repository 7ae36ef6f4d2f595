/* dotcamd: the camera program on a Linux board. `--board FILE` reads the
 * board's board.conf (libcamera or file camera, libgpiod lines, serial
 * device, store); the other options override it, and without a board file
 * they describe a PGM-file camera on a serial device (tests, benchmarks).
 * Start-up, main loop and shutdown are firmware/programs/program.c's. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "firmware/hal/linux/board_conf.h"
#include "firmware/hal/linux/camera_libcamera.h"
#include "firmware/hal/linux/gpio_gpiod.h"
#include "firmware/hal/linux/linux.h"
#include "firmware/programs/cli_args.h"
#include "firmware/programs/program.h"

static void usage(FILE *f)
{
    fprintf(f, "usage: dotcamd --board FILE [overrides]\n"
               "       dotcamd --port DEVICE --store DIR --images DIR --serial SERIAL [--fps N] [--baud N]\n"
               "  --board FILE    board.conf (boards/NAME/board.conf): camera, GPIO lines, serial, store\n"
               "  --port DEVICE   serial device to the host (e.g. /dev/ttyGS0)\n"
               "  --store DIR     calibration store (two slot files)\n"
               "  --images DIR    8-bit binary PGM frames, used in name order, round and round\n"
               "  --serial S      this camera's serial number (1..32 characters)\n"
               "  --write-protect-file PATH  a GPIO value file; '1' protects the store\n"
               "SIGUSR1 is one trigger edge when the board has no GPIO chip. Runs until SIGTERM.\n");
}

/* The SoC's serial number (Raspberry Pi: the device tree's), for serial = auto. */
static int serial_from_device_tree(char *out, size_t cap)
{
    const char *paths[2] = {"/proc/device-tree/serial-number", "/sys/firmware/devicetree/base/serial-number"};
    for (int k = 0; k < 2; k++) {
        FILE *f = fopen(paths[k], "rb");
        if (f == NULL)
            continue;
        char buf[64] = {0};
        size_t n = fread(buf, 1, sizeof buf - 1, f);
        fclose(f);
        buf[n] = '\0';
        const char *s = buf;
        while (*s == '0' && s[1] != '\0')
            s++;
        if (*s != '\0' && strlen(s) < cap) {
            strcpy(out, s);
            return 0;
        }
    }
    return -1;
}

/* Every back-end's camera as the app sees it: lit by the strobe/LED line
 * while it captures (when the board has one), and its failures in the log
 * (the journal): the first of a run with the camera's reason, and when
 * frames come back, never a line per frame. */
typedef struct {
    dc_camera inner;
    dc_gpiod *strobe; /* NULL: no strobe line */
    int failing;
} watched_camera;

static void watched_info(void *ctx, dc_camera_info *info)
{
    watched_camera *s = ctx;
    s->inner.get_info(s->inner.ctx, info);
}

static const char *watched_last_error(void *ctx)
{
    watched_camera *s = ctx;
    return s->inner.last_error != NULL ? s->inner.last_error(s->inner.ctx) : NULL;
}

static int watched_capture(void *ctx, dc_camera_frame *frame)
{
    watched_camera *s = ctx;
    if (s->strobe != NULL)
        dc_gpiod_set_strobe(s->strobe, 1);
    int r = s->inner.capture(s->inner.ctx, frame);
    if (s->strobe != NULL)
        dc_gpiod_set_strobe(s->strobe, 0);
    if (r != 0 && !s->failing) {
        const char *why = watched_last_error(s);
        fprintf(stderr, "dotcamd: camera: %s\n", why != NULL && why[0] != '\0' ? why : "capture failed");
    } else if (r == 0 && s->failing) {
        fprintf(stderr, "dotcamd: camera: frames again\n");
    }
    s->failing = r != 0;
    return r;
}

/* The board's back-ends. */
typedef struct {
    dc_board_conf conf;
    const char *write_protect_file;
    dc_linux_files_cam files;
    dc_libcamera *libcam;
    dc_linux_serial link;
    dc_gpiod gpiod;
    dc_linux_gpio value_gpio;
    watched_camera watched;
} board;

static void close_files(void *files) { dc_linux_files_cam_close(files); }
static void close_libcamera(void *libcam) { dc_libcamera_close(libcam); }
static void close_gpiod(void *gpiod) { dc_gpiod_close(gpiod); }

/* Camera, serial link, GPIO, then the stores: each one missing or busy
 * stops the program with a line that names it. */
static int open_board(void *ctx, dc_program *p, dc_app_config *cfg)
{
    board *b = ctx;
    dc_board_conf *conf = &b->conf;
    char err[700];
    dc_clock clock = dc_monotonic_clock();
    cfg->clock = clock;
    if (conf->camera == DC_BOARD_CAMERA_FILES) {
        if (dc_linux_files_cam_open(&b->files, conf->images, conf->fps_milli / 1000.0, clock, err, sizeof err) !=
            0) {
            fprintf(stderr, "dotcamd: camera: %s\n", err);
            return -1;
        }
        dc_program_on_close(p, close_files, &b->files);
        cfg->camera = dc_linux_files_cam_hal(&b->files);
    } else {
        dc_libcamera_config lc = {conf->camera_id, conf->width,       conf->height,
                                  conf->fps_milli, conf->exposure_us, conf->gain_milli};
        b->libcam = dc_libcamera_open(&lc, clock, err, sizeof err);
        if (b->libcam == NULL) {
            fprintf(stderr, "dotcamd: camera: %s\n", err);
            return -1;
        }
        dc_program_on_close(p, close_libcamera, b->libcam);
        cfg->camera = dc_libcamera_hal(b->libcam);
    }
    if (dc_linux_serial_open(&b->link, conf->serial_device, conf->baud, clock, err, sizeof err) != 0) {
        fprintf(stderr, "dotcamd: link: %s\n", err);
        return -1;
    }
    cfg->link = dc_linux_serial_hal(&b->link);
    if (conf->gpio_chip[0] != '\0') {
        static const dc_gpiod_bias bias[4] = {DC_GPIOD_BIAS_AS_IS, DC_GPIOD_BIAS_DISABLED, DC_GPIOD_BIAS_PULL_UP,
                                              DC_GPIOD_BIAS_PULL_DOWN}; /* by dc_board_bias */
        dc_gpiod_config gc = {conf->gpio_chip,
                              conf->trigger_line,
                              conf->strobe_line,
                              conf->write_protect_line,
                              conf->write_protect_active_low,
                              conf->debounce_us,
                              bias[conf->write_protect_bias],
                              NULL};
        if (dc_gpiod_open(&b->gpiod, &gc, err, sizeof err) != 0) {
            fprintf(stderr, "dotcamd: gpio: %s\n", err);
            return -1;
        }
        dc_program_on_close(p, close_gpiod, &b->gpiod);
        cfg->gpio = dc_gpiod_hal(&b->gpiod);
        /* Which library and debounce a board runs with, for its log. */
        fprintf(stderr, "dotcamd: gpio: chip %s through libgpiod %s, trigger debounce %u us%s\n", conf->gpio_chip,
                dc_gpiod_api == 2 ? "2" : "1.6", (unsigned)conf->debounce_us,
                b->gpiod.kernel_debounce_us != 0 ? " (the kernel's too)" : "");
        if (conf->strobe_line[0] != '\0')
            b->watched.strobe = &b->gpiod;
    } else {
        b->value_gpio.write_protect_path = b->write_protect_file;
        cfg->gpio = dc_linux_gpio_hal(&b->value_gpio);
    }
    b->watched.inner = cfg->camera;
    cfg->camera = (dc_camera){&b->watched, watched_info, watched_capture, watched_last_error};
    if (dc_program_open_stores(p, cfg, conf->store,
                               " (check 'store' in the board file and that the folder is writable)",
                               " (check 'store' in the board file)") != 0)
        return -1;
    if (strcmp(conf->serial, "auto") == 0 && serial_from_device_tree(conf->serial, sizeof conf->serial) != 0) {
        fprintf(stderr, "dotcamd: serial = auto, but this board has no device-tree serial number; "
                        "set 'serial' in the board file or pass --serial\n");
        return -1;
    }
    cfg->serial = conf->serial;
    cfg->board = conf->name;
    return 0;
}

static void announce(void *ctx, const dc_program *p)
{
    const board *b = ctx;
    fprintf(stderr, "dotcamd: %s on %s, %s %dx%d, %zu bytes of memory, %s\n", b->conf.serial,
            b->conf.serial_device, p->camera.sensor, (int)p->camera.width, (int)p->camera.height, p->mem_bytes,
            p->app.calib_len ? "calibration loaded" : "no calibration");
}

int main(int argc, char **argv)
{
    static board b;
    const char *port = NULL, *store_dir = NULL, *images = NULL, *serial = NULL, *board_file = NULL;
    double fps = 0;
    long baud = 0;
    const dc_cli_option options[] = {
        DC_CLI_TEXT("--port", &port),
        DC_CLI_TEXT("--store", &store_dir),
        DC_CLI_TEXT("--images", &images),
        DC_CLI_TEXT("--serial", &serial),
        DC_CLI_TEXT("--board", &board_file),
        DC_CLI_TEXT("--write-protect-file", &b.write_protect_file),
        DC_CLI_REAL("--fps", &fps, 0.1, 1000, "--fps '%s': give frames per second from 0.1 to 1000"),
        DC_CLI_WHOLE("--baud", &baud, 50, 20000000, "--baud '%s': give a rate in bit/s from 50 to 20000000"),
    };
    dc_cli_args cli;
    dc_cli_args_init(&cli, "dotcamd", usage, argc, argv);
    dc_cli_step step = dc_cli_read(&cli, options, sizeof options / sizeof options[0]);
    if (step != DC_CLI_END)
        return step == DC_CLI_HELP ? DC_PROGRAM_EXIT_OK : DC_PROGRAM_EXIT_START;
    char err[700];
    dc_board_conf *conf = &b.conf;
    if (board_file != NULL) {
        if (dc_board_conf_load(conf, board_file, err, sizeof err) != 0) {
            fprintf(stderr, "dotcamd: %s\n", err);
            return DC_PROGRAM_EXIT_START;
        }
    } else {
        if (port == NULL || store_dir == NULL || images == NULL || serial == NULL) {
            fprintf(stderr, "dotcamd: --board, or --port, --store, --images and --serial, are required\n");
            usage(stderr);
            return DC_PROGRAM_EXIT_START;
        }
        static const char files_defaults[] = "camera = files\nimages = -\n";
        dc_board_conf_parse(conf, files_defaults, sizeof files_defaults - 1, "defaults", err, sizeof err);
        conf->fps_milli = 10000;
    }
    /* The command line overrides the board file. */
    if (images != NULL) {
        conf->camera = DC_BOARD_CAMERA_FILES;
        snprintf(conf->images, sizeof conf->images, "%s", images);
    }
    if (port != NULL)
        snprintf(conf->serial_device, sizeof conf->serial_device, "%s", port);
    if (store_dir != NULL)
        snprintf(conf->store, sizeof conf->store, "%s", store_dir);
    if (serial != NULL && strlen(serial) < sizeof conf->serial)
        strcpy(conf->serial, serial);
    if (fps > 0)
        conf->fps_milli = (uint32_t)(fps * 1000 + 0.5);
    if (baud > 0)
        conf->baud = (uint32_t)baud;

    static const dc_program_def def = {"dotcamd", "", dc_linux_gpio_on_sigusr1, &b, open_board, announce};
    static dc_program program;
    return dc_program_main(&program, &def);
}
