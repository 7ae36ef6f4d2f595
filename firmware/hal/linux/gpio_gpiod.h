/* GPIO through libgpiod 1.6 behind hal/gpio.h: a trigger input counted on
 * rising edges with a debounce, a strobe/LED output and a write-protect
 * input. Lines are looked up by the names in board.conf (or taken by offset
 * when the name is a number). A libgpiod 2 backend is one more such file. */
#ifndef DC_LINUX_GPIO_GPIOD_H
#define DC_LINUX_GPIO_GPIOD_H

#include <stddef.h>
#include <stdint.h>

#include "firmware/hal/gpio.h"

struct gpiod_chip;
struct gpiod_line;

typedef struct {
    const char *chip;          /* name, path, label or number, as gpiod_chip_open_lookup takes */
    const char *trigger;       /* NULL or "": no trigger input */
    const char *strobe;        /* NULL or "": no strobe output */
    const char *write_protect; /* NULL or "": never protected */
    int write_protect_active_low;
    uint32_t debounce_us;
} dc_gpiod_config;

typedef struct {
    struct gpiod_chip *chip;
    struct gpiod_line *trigger, *strobe, *write_protect;
    uint32_t debounce_us;
    uint32_t edges;
    uint64_t last_edge_ns;
    int have_edge;
    uint32_t bounces; /* edges dropped by the debounce */
} dc_gpiod;

/* 0, or -1 with a message that names the chip or line and what to check. */
int dc_gpiod_open(dc_gpiod *g, const dc_gpiod_config *cfg, char *err, size_t err_cap);
void dc_gpiod_close(dc_gpiod *g);
dc_gpio dc_gpiod_hal(dc_gpiod *g);
/* Drives the strobe/LED output (no-op without one). */
void dc_gpiod_set_strobe(dc_gpiod *g, int on);

#endif
