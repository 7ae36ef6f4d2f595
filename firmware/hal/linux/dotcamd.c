/* dotcamd: the camera program on a Linux board. This build takes frames from
 * a folder of PGM images (a libcamera camera is the next HAL file), talks
 * over a serial device, and keeps the calibration in the A/B store. */
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "firmware/app/app.h"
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
    fprintf(f, "usage: dotcamd --port DEVICE --store DIR --images DIR --serial SERIAL\n"
               "               [--board NAME] [--fps N] [--baud N] [--write-protect-file PATH]\n"
               "  --port DEVICE   serial device to the host (e.g. /dev/ttyGS0)\n"
               "  --store DIR     calibration store (two slot files)\n"
               "  --images DIR    8-bit binary PGM frames, used in name order, round and round\n"
               "  --serial S      this camera's serial number (1..32 characters)\n"
               "  --write-protect-file PATH  a GPIO value file; '1' protects the store\n"
               "SIGUSR1 is one trigger edge. Runs until SIGTERM.\n");
}

int main(int argc, char **argv)
{
    const char *port = NULL, *store_dir = NULL, *images = NULL, *serial = NULL, *board = "linux", *wp = NULL;
    double fps = 10;
    long baud = 921600;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage(stdout);
            return 0;
        }
        if (v == NULL) {
            fprintf(stderr, "dotcamd: %s needs a value\n", a);
            return 2;
        }
        i++;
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
        else if (strcmp(a, "--fps") == 0)
            fps = strtod(v, NULL);
        else if (strcmp(a, "--baud") == 0)
            baud = strtol(v, NULL, 10);
        else {
            fprintf(stderr, "dotcamd: unknown option '%s'\n", a);
            usage(stderr);
            return 2;
        }
    }
    if (port == NULL || store_dir == NULL || images == NULL || serial == NULL) {
        fprintf(stderr, "dotcamd: --port, --store, --images and --serial are required\n");
        usage(stderr);
        return 2;
    }
    char err[600];
    dc_clock clock = dc_linux_clock();
    static dc_store_ab store;
    if (dc_store_ab_open(&store, store_dir) != 0) {
        fprintf(stderr, "dotcamd: store: %s\n", store.err);
        return 2;
    }
    static dc_linux_files_cam cam;
    if (dc_linux_files_cam_open(&cam, images, fps, clock, err, sizeof err) != 0) {
        fprintf(stderr, "dotcamd: camera: %s\n", err);
        return 2;
    }
    static dc_linux_serial link;
    if (dc_linux_serial_open(&link, port, (uint32_t)baud, clock, err, sizeof err) != 0) {
        fprintf(stderr, "dotcamd: link: %s\n", err);
        return 2;
    }
    static dc_linux_gpio gpio;
    gpio.write_protect_path = wp;

    dc_app_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.camera = dc_linux_files_cam_hal(&cam);
    cfg.link = dc_linux_serial_hal(&link);
    cfg.gpio = dc_linux_gpio_hal(&gpio);
    cfg.store = dc_store_ab_hal(&store);
    cfg.clock = clock;
    cfg.serial = serial;
    cfg.board = board;
    size_t mem_bytes = dc_app_memory_bytes(cam.width, cam.height);
    void *mem = malloc(mem_bytes); /* the app's one allocation, for its whole life */
    static dc_app app;
    if (mem == NULL || dc_app_init(&app, &cfg, mem, mem_bytes, err, sizeof err) != 0) {
        fprintf(stderr, "dotcamd: %s\n", mem ? err : "out of memory");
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
    fprintf(stderr, "dotcamd: %s on %s, %u images of %dx%d, %zu bytes of memory, %s\n", serial, port, cam.count,
            (int)cam.width, (int)cam.height, mem_bytes, app.calib_len ? "calibration loaded" : "no calibration");
    while (!stop_requested)
        dc_app_step(&app);
    dc_linux_files_cam_close(&cam);
    free(mem);
    return 0;
}
