/* HAL parts for a Linux camera board that need nothing beyond POSIX:
 * frames from image files, a termios serial link and GPIO levels read from
 * value files (sysfs or a test's file). The libcamera camera
 * (camera_libcamera.h), libgpiod lines (gpio_gpiod.h) and board.conf
 * (board_conf.h) have headers of their own; the monotonic clock, shared
 * with the emulator, is firmware/hal/clock.h's. */
#ifndef DC_HAL_LINUX_H
#define DC_HAL_LINUX_H

#include <stddef.h>
#include <stdint.h>

#include "firmware/hal/camera.h"
#include "firmware/hal/clock.h"
#include "firmware/hal/gpio.h"
#include "firmware/hal/link.h"

#define DC_LINUX_MAX_FILES 4096
#define DC_LINUX_PATH_MAX 512

/* ---- camera: 8-bit binary PGM (P5) files of one size, taken in name order,
 * round and round; the pixel buffer is allocated once at open. ---- */
typedef struct {
    char dir[DC_LINUX_PATH_MAX];
    char (*names)[256];
    uint32_t count, next;
    int32_t width, height;
    uint32_t max_rate_mfps;
    uint8_t *pixels;
    uint32_t sequence;
    dc_clock clock;
    char why[300]; /* the last failed frame: "NAME: why", for the host's LOG */
} dc_linux_files_cam;

int dc_linux_files_cam_open(dc_linux_files_cam *c, const char *dir, double fps, dc_clock clock, char *err,
                            size_t err_cap);
void dc_linux_files_cam_close(dc_linux_files_cam *c);
dc_camera dc_linux_files_cam_hal(dc_linux_files_cam *c);

/* Reads the header of a binary PGM; 0 or -1. *data_offset is where pixels start. */
int dc_linux_pgm_header(const uint8_t *buf, size_t len, int32_t *w, int32_t *h, size_t *data_offset);
/* The same, and on -1 *why says what is wrong. */
int dc_linux_pgm_parse(const uint8_t *buf, size_t len, int32_t *w, int32_t *h, size_t *data_offset,
                       const char **why);

/* ---- link: a serial device in raw mode, non-blocking; reopened after a
 * hang-up (a USB gadget port whose host went away). ---- */
typedef struct {
    char path[DC_LINUX_PATH_MAX];
    uint32_t baud;
    int fd;
    uint64_t retry_at_us;
    dc_clock clock;
} dc_linux_serial;

int dc_linux_serial_open(dc_linux_serial *s, const char *path, uint32_t baud, dc_clock clock, char *err,
                         size_t err_cap);
dc_link dc_linux_serial_hal(dc_linux_serial *s);
/* Sets a rate that has no Bxxx constant (termios2, BOTHER); 0 or -1. */
int dc_linux_serial_set_any_baud(int fd, uint32_t baud);

/* ---- gpio: levels from value files ("0"/"1"), edges on SIGUSR1. ---- */
typedef struct {
    const char *write_protect_path; /* NULL: never asserted */
} dc_linux_gpio;

dc_gpio dc_linux_gpio_hal(dc_linux_gpio *g);
void dc_linux_gpio_on_sigusr1(int sig);

#endif
