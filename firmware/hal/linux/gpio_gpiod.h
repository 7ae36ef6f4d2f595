/* GPIO through libgpiod behind hal/gpio.h: a trigger input counted on
 * rising edges with a debounce, a strobe/LED output and a write-protect
 * input. Lines are looked up by the names in board.conf (or taken by offset
 * when the name is a number). One build calls libgpiod 1.6 or 2.x, chosen by
 * firmware.mk from pkg-config (gpio_gpiod_v1.c or gpio_gpiod_v2.c behind
 * gpio_gpiod_lib.h); nothing here depends on which. */
#ifndef DC_LINUX_GPIO_GPIOD_H
#define DC_LINUX_GPIO_GPIOD_H

#include <stddef.h>
#include <stdint.h>

#include "firmware/hal/gpio.h"

/* The write-protect input's bias, as gpioset's --bias names them. */
typedef enum {
    DC_GPIOD_BIAS_AS_IS = 0, /* leave what the board (device tree) set */
    DC_GPIOD_BIAS_DISABLED,
    DC_GPIOD_BIAS_PULL_UP,
    DC_GPIOD_BIAS_PULL_DOWN
} dc_gpiod_bias;

typedef struct {
    const char *chip;          /* label, name, number or path, looked up as libgpiod 1.6's gpiod_chip_open_lookup */
    const char *trigger;       /* NULL or "": no trigger input */
    const char *strobe;        /* NULL or "": no strobe output */
    const char *write_protect; /* NULL or "": never protected */
    int write_protect_active_low;
    uint32_t debounce_us;
    dc_gpiod_bias write_protect_bias;
    /* Where the chips' device nodes are; NULL: /dev. Tests give a folder of
     * their own. (libgpiod 1.6 looks in /dev itself and ignores this.) */
    const char *dev_dir;
} dc_gpiod_config;

/* The library's handles, defined by the one back-end a build has. */
struct dc_gpiod_lib;

typedef struct {
    struct dc_gpiod_lib *lib;
    uint32_t debounce_us;        /* the software rule: edges closer than this to the last are bounces */
    uint32_t kernel_debounce_us; /* what the kernel debounces the trigger by (0: none; 1.6 cannot ask) */
    uint32_t edges;
    uint64_t last_edge_ns;
    int have_edge;
    uint32_t bounces; /* edges dropped by the software rule */
} dc_gpiod;

/* Which libgpiod this build calls: 1 (1.6) or 2 (2.x). */
extern const int dc_gpiod_api;

/* 0, or -1 with a message that names the chip or line and what to check. */
int dc_gpiod_open(dc_gpiod *g, const dc_gpiod_config *cfg, char *err, size_t err_cap);
void dc_gpiod_close(dc_gpiod *g);
dc_gpio dc_gpiod_hal(dc_gpiod *g);
/* Drives the strobe/LED output (no-op without one). */
void dc_gpiod_set_strobe(dc_gpiod *g, int on);

#endif
