/* board.conf: one camera board's settings, `key = value` lines, `#` starts
 * a comment. Every key is known and checked; an error names the file, the
 * line and the key, so a field engineer can fix it without the source. */
#ifndef DC_LINUX_BOARD_CONF_H
#define DC_LINUX_BOARD_CONF_H

#include <stddef.h>
#include <stdint.h>

#define DC_BOARD_STR_MAX 128

typedef enum { DC_BOARD_CAMERA_LIBCAMERA = 0, DC_BOARD_CAMERA_FILES = 1 } dc_board_camera_kind;
/* write_protect_bias: as-is (the device tree's), disabled, pull-up, pull-down. */
typedef enum {
    DC_BOARD_BIAS_AS_IS = 0,
    DC_BOARD_BIAS_DISABLED,
    DC_BOARD_BIAS_PULL_UP,
    DC_BOARD_BIAS_PULL_DOWN
} dc_board_bias;

typedef struct {
    char name[33];                    /* reported to the host as the board */
    char serial[33];                  /* "auto": the SoC's serial number */
    dc_board_camera_kind camera;
    char camera_id[DC_BOARD_STR_MAX]; /* libcamera id or a part of it; empty: the first */
    char images[DC_BOARD_STR_MAX];    /* camera = files: a folder of PGM frames */
    int32_t width, height;            /* sensor mode, px */
    uint32_t fps_milli;               /* frame rate, milli-fps */
    uint32_t exposure_us;             /* 0: automatic exposure */
    uint32_t gain_milli;              /* analogue gain x1000, 0: automatic */
    char serial_device[DC_BOARD_STR_MAX];
    uint32_t baud;
    char gpio_chip[DC_BOARD_STR_MAX];       /* empty: no GPIO */
    char trigger_line[DC_BOARD_STR_MAX];    /* line name or offset; empty: none */
    char strobe_line[DC_BOARD_STR_MAX];
    char write_protect_line[DC_BOARD_STR_MAX];
    int write_protect_active_low;
    dc_board_bias write_protect_bias; /* the line's pull, set when it is requested */
    uint32_t debounce_us;
    char store[DC_BOARD_STR_MAX];
    uint32_t pixel_nm;                /* pixel pitch in nm (documentation for the host) */
} dc_board_conf;

/* Fills conf with defaults, then the file's values. 0, or -1 with a message
 * in err ("board.conf:12: key 'baud': ..."). */
int dc_board_conf_load(dc_board_conf *conf, const char *path, char *err, size_t err_cap);
/* The same over text in memory (name is used in messages). */
int dc_board_conf_parse(dc_board_conf *conf, const char *text, size_t len, const char *name, char *err,
                        size_t err_cap);

#endif
