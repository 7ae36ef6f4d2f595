/* dotcamd: the camera program on a Linux board. `--board FILE` reads the
 * board's board.conf (libcamera or file camera, libgpiod lines, serial
 * device, store); the other options override it, and without a board file
 * they describe a PGM-file camera on a serial device (tests, benchmarks). */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "firmware/app/app.h"
#include "firmware/hal/cli_args.h"
#include "firmware/hal/linux/board_conf.h"
#include "firmware/hal/linux/camera_libcamera.h"
#include "firmware/hal/linux/gpio_gpiod.h"
#include "firmware/hal/linux/linux.h"
#include "firmware/hal/store_ab.h"

static volatile sig_atomic_t stop_requested;
static void on_stop(int sig)
{
    (void)sig;
    stop_requested = 1;
}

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

/* A camera that lights the strobe/LED line while it captures. */
typedef struct {
    dc_camera inner;
    dc_gpiod *gpio;
} strobed_camera;

static void strobed_info(void *ctx, dc_camera_info *info)
{
    strobed_camera *s = ctx;
    s->inner.get_info(s->inner.ctx, info);
}

static int strobed_capture(void *ctx, dc_camera_frame *frame)
{
    strobed_camera *s = ctx;
    dc_gpiod_set_strobe(s->gpio, 1);
    int r = s->inner.capture(s->inner.ctx, frame);
    dc_gpiod_set_strobe(s->gpio, 0);
    return r;
}

int main(int argc, char **argv)
{
    const char *port = NULL, *store_dir = NULL, *images = NULL, *serial = NULL, *board = NULL, *wp = NULL;
    double fps = 0;
    long baud = 0;
    dc_cli_args cli;
    dc_cli_args_init(&cli, "dotcamd", usage, argc, argv);
    const char *a, *v;
    dc_cli_step step;
    while ((step = dc_cli_next(&cli, &a, &v)) == DC_CLI_OPTION) {
        if (strcmp(a, "--port") == 0)
            port = v;
        else if (strcmp(a, "--store") == 0)
            store_dir = v;
        else if (strcmp(a, "--images") == 0)
            images = v;
        else if (strcmp(a, "--serial") == 0)
            serial = v;
        else if (strcmp(a, "--board") == 0)
            board = v;
        else if (strcmp(a, "--write-protect-file") == 0)
            wp = v;
        else if (strcmp(a, "--fps") == 0) {
            char *end = NULL;
            fps = strtod(v, &end);
            if (*v == '\0' || *end != '\0' || !(fps >= 0.1 && fps <= 1000)) {
                fprintf(stderr, "dotcamd: --fps '%s': give frames per second from 0.1 to 1000\n", v);
                return 2;
            }
        } else if (strcmp(a, "--baud") == 0) {
            if (dc_cli_long(v, 50, 20000000, &baud) != 0) {
                fprintf(stderr, "dotcamd: --baud '%s': give a rate in bit/s from 50 to 20000000\n", v);
                return 2;
            }
        } else {
            step = dc_cli_unknown(&cli, a);
            break;
        }
    }
    if (step != DC_CLI_END)
        return step == DC_CLI_HELP ? 0 : 2;
    char err[700];
    static dc_board_conf conf;
    if (board != NULL) {
        if (dc_board_conf_load(&conf, board, err, sizeof err) != 0) {
            fprintf(stderr, "dotcamd: %s\n", err);
            return 2;
        }
    } else {
        if (port == NULL || store_dir == NULL || images == NULL || serial == NULL) {
            fprintf(stderr, "dotcamd: --board, or --port, --store, --images and --serial, are required\n");
            usage(stderr);
            return 2;
        }
        static const char files_defaults[] = "camera = files\nimages = -\n";
        dc_board_conf_parse(&conf, files_defaults, sizeof files_defaults - 1, "defaults", err, sizeof err);
        conf.fps_milli = 10000;
    }
    /* The command line overrides the board file. */
    if (images != NULL) {
        conf.camera = DC_BOARD_CAMERA_FILES;
        snprintf(conf.images, sizeof conf.images, "%s", images);
    }
    if (port != NULL)
        snprintf(conf.serial_device, sizeof conf.serial_device, "%s", port);
    if (store_dir != NULL)
        snprintf(conf.store, sizeof conf.store, "%s", store_dir);
    if (serial != NULL && strlen(serial) < sizeof conf.serial)
        strcpy(conf.serial, serial);
    if (fps > 0)
        conf.fps_milli = (uint32_t)(fps * 1000 + 0.5);
    if (baud > 0)
        conf.baud = (uint32_t)baud;

    dc_clock clock = dc_monotonic_clock();
    dc_camera camera;
    static dc_linux_files_cam files;
    dc_libcamera *libcam = NULL;
    if (conf.camera == DC_BOARD_CAMERA_FILES) {
        if (dc_linux_files_cam_open(&files, conf.images, conf.fps_milli / 1000.0, clock, err, sizeof err) != 0) {
            fprintf(stderr, "dotcamd: camera: %s\n", err);
            return 2;
        }
        camera = dc_linux_files_cam_hal(&files);
    } else {
        dc_libcamera_config lc = {conf.camera_id, conf.width, conf.height, conf.fps_milli, conf.exposure_us,
                                  conf.gain_milli};
        libcam = dc_libcamera_open(&lc, clock, err, sizeof err);
        if (libcam == NULL) {
            fprintf(stderr, "dotcamd: camera: %s\n", err);
            return 2;
        }
        camera = dc_libcamera_hal(libcam);
    }
    static dc_linux_serial link;
    if (dc_linux_serial_open(&link, conf.serial_device, conf.baud, clock, err, sizeof err) != 0) {
        fprintf(stderr, "dotcamd: link: %s\n", err);
        dc_libcamera_close(libcam);
        return 2;
    }
    static dc_gpiod gpiod;
    static dc_linux_gpio value_gpio;
    static strobed_camera strobed;
    dc_gpio gpio;
    if (conf.gpio_chip[0] != '\0') {
        dc_gpiod_config gc = {conf.gpio_chip, conf.trigger_line, conf.strobe_line, conf.write_protect_line,
                              conf.write_protect_active_low, conf.debounce_us};
        if (dc_gpiod_open(&gpiod, &gc, err, sizeof err) != 0) {
            fprintf(stderr, "dotcamd: gpio: %s\n", err);
            dc_libcamera_close(libcam);
            return 2;
        }
        gpio = dc_gpiod_hal(&gpiod);
        if (conf.strobe_line[0] != '\0') {
            strobed.inner = camera;
            strobed.gpio = &gpiod;
            camera.ctx = &strobed;
            camera.get_info = strobed_info;
            camera.capture = strobed_capture;
        }
    } else {
        value_gpio.write_protect_path = wp;
        gpio = dc_linux_gpio_hal(&value_gpio);
    }
    static dc_store_ab store;
    if (dc_store_ab_open(&store, conf.store) != 0) {
        fprintf(stderr, "dotcamd: store: %s (check 'store' in the board file and that the folder is writable)\n",
                store.err);
        dc_libcamera_close(libcam);
        return 2;
    }

    /* The station key has its own power-safe A/B store in STORE/key. */
    static dc_store_ab key_store;
    if (dc_store_ab_open_in(&key_store, conf.store, "key") != 0) {
        fprintf(stderr, "dotcamd: key store: %s (check 'store' in the board file)\n", key_store.err);
        dc_libcamera_close(libcam);
        return 2;
    }

    if (strcmp(conf.serial, "auto") == 0 && serial_from_device_tree(conf.serial, sizeof conf.serial) != 0) {
        fprintf(stderr, "dotcamd: serial = auto, but this board has no device-tree serial number; "
                        "set 'serial' in the board file or pass --serial\n");
        dc_libcamera_close(libcam);
        return 2;
    }

    dc_camera_info info;
    camera.get_info(camera.ctx, &info);
    dc_app_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.camera = camera;
    cfg.link = dc_linux_serial_hal(&link);
    cfg.gpio = gpio;
    cfg.store = dc_store_ab_hal(&store);
    cfg.key_store = dc_store_ab_hal(&key_store);
    cfg.clock = clock;
    cfg.serial = conf.serial;
    cfg.board = conf.name;
    size_t mem_bytes = dc_app_memory_bytes(info.width, info.height);
    void *mem = malloc(mem_bytes); /* the app's one allocation, for its whole life */
    static dc_app app;
    if (mem == NULL || dc_app_init(&app, &cfg, mem, mem_bytes, err, sizeof err) != 0) {
        fprintf(stderr, "dotcamd: %s\n", mem ? err : "out of memory");
        dc_libcamera_close(libcam);
        return 2;
    }
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sigemptyset(&sa.sa_mask);
    sa.sa_handler = dc_linux_gpio_on_sigusr1;
    sigaction(SIGUSR1, &sa, NULL);
    sa.sa_handler = on_stop;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    sa.sa_handler = SIG_IGN;
    sigaction(SIGPIPE, &sa, NULL);
    fprintf(stderr, "dotcamd: %s on %s, %s %dx%d, %zu bytes of memory, %s\n", conf.serial, conf.serial_device,
            info.sensor, (int)info.width, (int)info.height, mem_bytes,
            app.calib_len ? "calibration loaded" : "no calibration");
    while (!stop_requested)
        dc_app_step(&app);
    dc_libcamera_close(libcam);
    if (conf.gpio_chip[0] != '\0')
        dc_gpiod_close(&gpiod);
    if (conf.camera == DC_BOARD_CAMERA_FILES)
        dc_linux_files_cam_close(&files);
    free(mem);
    return 0;
}
