/* gpio_gpiod_lib.h over libgpiod 1.6 (Debian 12): a chip handle and one
 * gpiod_line per role. libgpiod 1.6 looks chips up in /dev itself, and its
 * uAPI (v1) has no debounce: the software rule is the only one. */
#include <errno.h>
#include <gpiod.h>
#include <stdlib.h>
#include <time.h>

#include "firmware/hal/linux/gpio_gpiod_lib.h"

const int dc_gpiod_api = 1;

struct dc_gpiod_lib {
    struct gpiod_chip *chip;
    struct gpiod_line *lines[DC_GPIOD_ROLES];
};

struct dc_gpiod_lib *dc_gpiod_lib_open(const char *descr, const char *dev_dir)
{
    (void)dev_dir;
    struct dc_gpiod_lib *lib = calloc(1, sizeof *lib);
    if (lib == NULL)
        return NULL;
    lib->chip = gpiod_chip_open_lookup(descr);
    if (lib->chip == NULL) {
        int e = errno;
        free(lib);
        errno = e;
        return NULL;
    }
    return lib;
}

void dc_gpiod_lib_close(struct dc_gpiod_lib *lib)
{
    for (int k = 0; k < DC_GPIOD_ROLES; k++)
        if (lib->lines[k] != NULL)
            gpiod_line_release(lib->lines[k]);
    gpiod_chip_close(lib->chip);
    free(lib);
}

unsigned dc_gpiod_lib_num_lines(struct dc_gpiod_lib *lib) { return gpiod_chip_num_lines(lib->chip); }

int dc_gpiod_lib_find(struct dc_gpiod_lib *lib, const char *name, unsigned *offset)
{
    struct gpiod_line *line = gpiod_chip_find_line(lib->chip, name);
    if (line == NULL)
        return -1;
    *offset = gpiod_line_offset(line);
    return 0;
}

static int bias_flags(dc_gpiod_bias bias)
{
    switch (bias) {
    case DC_GPIOD_BIAS_DISABLED:
        return GPIOD_LINE_REQUEST_FLAG_BIAS_DISABLE;
    case DC_GPIOD_BIAS_PULL_UP:
        return GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP;
    case DC_GPIOD_BIAS_PULL_DOWN:
        return GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN;
    default:
        return 0;
    }
}

int dc_gpiod_lib_request(struct dc_gpiod_lib *lib, dc_gpiod_role role, unsigned offset, const dc_gpiod_request *rq,
                         uint32_t *kernel_debounce_us)
{
    *kernel_debounce_us = 0;
    struct gpiod_line *line = gpiod_chip_get_line(lib->chip, offset);
    if (line == NULL)
        return -1;
    int flags = (rq->active_low ? GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW : 0) | bias_flags(rq->bias);
    int rc = rq->use == DC_GPIOD_RISING_EDGES ? gpiod_line_request_rising_edge_events_flags(line, DC_GPIOD_CONSUMER,
                                                                                            flags)
             : rq->use == DC_GPIOD_OUTPUT_LOW ? gpiod_line_request_output_flags(line, DC_GPIOD_CONSUMER, flags, 0)
                                              : gpiod_line_request_input_flags(line, DC_GPIOD_CONSUMER, flags);
    if (rc != 0)
        return -1;
    lib->lines[role] = line;
    return 0;
}

int dc_gpiod_lib_read_edges(struct dc_gpiod_lib *lib, uint64_t *ts_ns, int cap, int *rising)
{
    struct gpiod_line *line = lib->lines[DC_GPIOD_TRIGGER];
    const struct timespec now = {0, 0};
    int n = 0;
    *rising = 0;
    while (line != NULL && n < cap && gpiod_line_event_wait(line, &now) == 1) {
        struct gpiod_line_event ev;
        if (gpiod_line_event_read(line, &ev) != 0)
            break;
        n++;
        if (ev.event_type == GPIOD_LINE_EVENT_RISING_EDGE)
            ts_ns[(*rising)++] = (uint64_t)ev.ts.tv_sec * 1000000000u + (uint64_t)ev.ts.tv_nsec;
    }
    return n;
}

int dc_gpiod_lib_get(struct dc_gpiod_lib *lib, dc_gpiod_role role)
{
    return lib->lines[role] == NULL ? 0 : gpiod_line_get_value(lib->lines[role]);
}

void dc_gpiod_lib_set(struct dc_gpiod_lib *lib, dc_gpiod_role role, int value)
{
    if (lib->lines[role] != NULL)
        gpiod_line_set_value(lib->lines[role], value);
}
