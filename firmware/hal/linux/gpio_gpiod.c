/* What the libgpiod back-end does whichever library generation it calls
 * (gpio_gpiod_lib.h): line lookup, the messages, the debounce, the HAL. */
#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "firmware/hal/linux/gpio_gpiod.h"
#include "firmware/hal/linux/gpio_gpiod_lib.h"

/* At most this many edge events are taken per poll, so a line that chatters
 * cannot hold up the app; the rest wait in the kernel's queue. */
#define EDGES_PER_POLL 64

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

static int has(const char *s) { return s != NULL && s[0] != '\0'; }

static const char *const role_names[DC_GPIOD_ROLES] = {"trigger", "strobe", "write-protect"};

/* Finds the line named name (an offset or a name; none given is no line)
 * and requests it for role: 0, or -1 with err saying why. */
static int request_line(dc_gpiod *g, const dc_gpiod_config *cfg, dc_gpiod_role role, const char *name,
                        const dc_gpiod_request *rq, char *err, size_t err_cap)
{
    if (!has(name))
        return 0;
    const char *what = role_names[role];
    unsigned offset;
    int found = parse_offset(name, &offset) == 0 ? offset < dc_gpiod_lib_num_lines(g->lib)
                                                 : dc_gpiod_lib_find(g->lib, name, &offset) == 0;
    if (!found) {
        snprintf(err, err_cap,
                 "GPIO %s line '%s' not found on chip %s (check the names with `gpioinfo %s`, or give an offset)",
                 what, name, cfg->chip, cfg->chip);
        return -1;
    }
    uint32_t kernel_us = 0;
    if (dc_gpiod_lib_request(g->lib, role, offset, rq, &kernel_us) != 0) {
        snprintf(err, err_cap, "GPIO %s line '%s' cannot be requested: %s (`gpioinfo` shows who uses it)", what,
                 name, strerror(errno));
        return -1;
    }
    if (role == DC_GPIOD_TRIGGER)
        g->kernel_debounce_us = kernel_us;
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
    g->lib = dc_gpiod_lib_open(cfg->chip, cfg->dev_dir);
    if (g->lib == NULL) {
        snprintf(err, err_cap,
                 "GPIO chip '%s' not found: %s (check gpio_chip in board.conf against `gpiodetect`, and that "
                 "the user is in the 'gpio' group)",
                 cfg->chip, strerror(errno));
        return -1;
    }
    const dc_gpiod_request trigger = {DC_GPIOD_RISING_EDGES, 0, DC_GPIOD_BIAS_AS_IS, cfg->debounce_us};
    const dc_gpiod_request strobe = {DC_GPIOD_OUTPUT_LOW, 0, DC_GPIOD_BIAS_AS_IS, 0};
    const dc_gpiod_request wp = {DC_GPIOD_INPUT, cfg->write_protect_active_low, cfg->write_protect_bias, 0};
    if (request_line(g, cfg, DC_GPIOD_TRIGGER, cfg->trigger, &trigger, err, err_cap) != 0 ||
        request_line(g, cfg, DC_GPIOD_STROBE, cfg->strobe, &strobe, err, err_cap) != 0 ||
        request_line(g, cfg, DC_GPIOD_WRITE_PROTECT, cfg->write_protect, &wp, err, err_cap) != 0) {
        dc_gpiod_close(g);
        return -1;
    }
    return 0;
}

void dc_gpiod_close(dc_gpiod *g)
{
    if (g->lib != NULL)
        dc_gpiod_lib_close(g->lib);
    memset(g, 0, sizeof *g);
}

/* Drains the kernel's event queue without waiting. The kernel timestamps
 * each edge, so the debounce holds however late the app polls. The rule
 * stays when the kernel debounces too: rising edges it lets through are
 * some twice its period apart (the level holds for the period each way), so
 * the rule drops none of them, and it still holds where the kernel could
 * not debounce. */
static uint32_t gpiod_edges(void *ctx)
{
    dc_gpiod *g = ctx;
    if (g->lib == NULL)
        return g->edges;
    uint64_t ts[EDGES_PER_POLL];
    const uint64_t window_ns = (uint64_t)g->debounce_us * 1000u;
    for (int taken = 0; taken < EDGES_PER_POLL;) {
        int rising = 0;
        int n = dc_gpiod_lib_read_edges(g->lib, ts, EDGES_PER_POLL - taken, &rising);
        if (n <= 0)
            break;
        taken += n;
        for (int k = 0; k < rising; k++) {
            if (g->have_edge && ts[k] - g->last_edge_ns < window_ns) {
                g->bounces++;
                continue;
            }
            g->have_edge = 1;
            g->last_edge_ns = ts[k];
            g->edges++;
        }
    }
    return g->edges;
}

static int gpiod_write_protected(void *ctx)
{
    dc_gpiod *g = ctx;
    if (g->lib == NULL)
        return 0;
    /* A line that cannot be read (-1) protects the store. */
    return dc_gpiod_lib_get(g->lib, DC_GPIOD_WRITE_PROTECT) != 0;
}

void dc_gpiod_set_strobe(dc_gpiod *g, int on)
{
    if (g->lib != NULL)
        dc_gpiod_lib_set(g->lib, DC_GPIOD_STROBE, on ? 1 : 0);
}

dc_gpio dc_gpiod_hal(dc_gpiod *g)
{
    dc_gpio h = {g, gpiod_edges, gpiod_write_protected};
    return h;
}
