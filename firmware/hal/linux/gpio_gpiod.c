#include <errno.h>
#include <gpiod.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

#include "firmware/hal/linux/gpio_gpiod.h"

#define GPIOD_CONSUMER "dotcamd"

static int parse_offset(const char *s, unsigned *out)
{
    unsigned v = 0;
    if (*s == '\0' || strlen(s) > 5)
        return -1;
    for (; *s; s++) {
        if (*s < '0' || *s > '9')
            return -1;
        v = v * 10 + (unsigned)(*s - '0');
    }
    *out = v;
    return 0;
}

static struct gpiod_line *find_line(dc_gpiod *g, const char *chip, const char *name, const char *role, char *err,
                                    size_t err_cap)
{
    unsigned offset;
    struct gpiod_line *line =
        parse_offset(name, &offset) == 0 ? gpiod_chip_get_line(g->chip, offset) : gpiod_chip_find_line(g->chip, name);
    if (line == NULL)
        snprintf(err, err_cap,
                 "GPIO %s line '%s' not found on chip %s (check the names with `gpioinfo %s`, or give an offset)",
                 role, name, chip, chip);
    return line;
}

static int request_failed(const char *role, const char *name, char *err, size_t err_cap)
{
    snprintf(err, err_cap, "GPIO %s line '%s' cannot be requested: %s (`gpioinfo` shows who uses it)", role, name,
             strerror(errno));
    return -1;
}

static int has(const char *s) { return s != NULL && s[0] != '\0'; }

typedef enum { LINE_RISING_EDGES, LINE_OUTPUT, LINE_INPUT } line_use;

/* Finds the line named name (an offset or a name; none given is no line)
 * and requests it for use: 0 with *out set (NULL when not given), or -1
 * with err saying why and *out untouched. */
static int request_line(dc_gpiod *g, const char *chip, const char *name, const char *role, line_use use, int flags,
                        struct gpiod_line **out, char *err, size_t err_cap)
{
    if (!has(name))
        return 0;
    struct gpiod_line *line = find_line(g, chip, name, role, err, err_cap);
    if (line == NULL)
        return -1;
    int rc = use == LINE_RISING_EDGES ? gpiod_line_request_rising_edge_events(line, GPIOD_CONSUMER)
             : use == LINE_OUTPUT     ? gpiod_line_request_output(line, GPIOD_CONSUMER, 0)
                                      : gpiod_line_request_input_flags(line, GPIOD_CONSUMER, flags);
    if (rc != 0)
        return request_failed(role, name, err, err_cap);
    *out = line;
    return 0;
}

int dc_gpiod_open(dc_gpiod *g, const dc_gpiod_config *cfg, char *err, size_t err_cap)
{
    memset(g, 0, sizeof *g);
    g->debounce_us = cfg->debounce_us;
    if (!has(cfg->chip)) {
        snprintf(err, err_cap, "no GPIO chip given");
        return -1;
    }
    g->chip = gpiod_chip_open_lookup(cfg->chip);
    if (g->chip == NULL) {
        snprintf(err, err_cap,
                 "GPIO chip '%s' not found: %s (check gpio_chip in board.conf against `gpiodetect`, and that "
                 "the user is in the 'gpio' group)",
                 cfg->chip, strerror(errno));
        return -1;
    }
    int wp_flags = cfg->write_protect_active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0;
    if (request_line(g, cfg->chip, cfg->trigger, "trigger", LINE_RISING_EDGES, 0, &g->trigger, err, err_cap) != 0 ||
        request_line(g, cfg->chip, cfg->strobe, "strobe", LINE_OUTPUT, 0, &g->strobe, err, err_cap) != 0 ||
        request_line(g, cfg->chip, cfg->write_protect, "write-protect", LINE_INPUT, wp_flags, &g->write_protect, err,
                     err_cap) != 0) {
        dc_gpiod_close(g);
        return -1;
    }
    return 0;
}

void dc_gpiod_close(dc_gpiod *g)
{
    struct gpiod_line *lines[3] = {g->trigger, g->strobe, g->write_protect};
    for (int k = 0; k < 3; k++)
        if (lines[k] != NULL)
            gpiod_line_release(lines[k]);
    if (g->chip != NULL)
        gpiod_chip_close(g->chip);
    memset(g, 0, sizeof *g);
}

/* Drains the kernel's event queue without waiting. The kernel timestamps
 * each edge, so the debounce holds however late the app polls. */
static uint32_t gpiod_edges(void *ctx)
{
    dc_gpiod *g = ctx;
    if (g->trigger == NULL)
        return 0;
    const struct timespec now = {0, 0};
    for (int budget = 0; budget < 64 && gpiod_line_event_wait(g->trigger, &now) == 1; budget++) {
        struct gpiod_line_event ev;
        if (gpiod_line_event_read(g->trigger, &ev) != 0)
            break;
        if (ev.event_type != GPIOD_LINE_EVENT_RISING_EDGE)
            continue;
        uint64_t t = (uint64_t)ev.ts.tv_sec * 1000000000u + (uint64_t)ev.ts.tv_nsec;
        if (g->have_edge && t - g->last_edge_ns < (uint64_t)g->debounce_us * 1000u) {
            g->bounces++;
            continue;
        }
        g->have_edge = 1;
        g->last_edge_ns = t;
        g->edges++;
    }
    return g->edges;
}

static int gpiod_write_protected(void *ctx)
{
    dc_gpiod *g = ctx;
    if (g->write_protect == NULL)
        return 0;
    /* A line that cannot be read protects the store. */
    return gpiod_line_get_value(g->write_protect) != 0;
}

void dc_gpiod_set_strobe(dc_gpiod *g, int on)
{
    if (g->strobe != NULL)
        gpiod_line_set_value(g->strobe, on ? 1 : 0);
}

dc_gpio dc_gpiod_hal(dc_gpiod *g)
{
    dc_gpio h = {g, gpiod_edges, gpiod_write_protected};
    return h;
}
