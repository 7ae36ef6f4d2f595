/* gpio_gpiod_lib.h over libgpiod 2.x (Debian 13): a chip, one line request
 * per role (so a busy line is named), edge events read from the trigger's
 * request into a buffer. 2.x opens chips by path only, so the lookup of
 * libgpiod 1.6's gpiod_chip_open_lookup is done here; the trigger asks the
 * kernel for a debounce, which the kernel does in the chip where it can and
 * in software otherwise. */
#include <dirent.h>
#include <errno.h>
#include <gpiod.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "firmware/hal/linux/gpio_gpiod_lib.h"

const int dc_gpiod_api = 2;

/* Edge events read per call; the kernel queues more (EVENT_QUEUE). */
#define EVENT_BATCH 16
#define EVENT_QUEUE 256

struct dc_gpiod_lib {
    struct gpiod_chip *chip;
    unsigned num_lines;
    struct gpiod_line_request *requests[DC_GPIOD_ROLES];
    unsigned offsets[DC_GPIOD_ROLES];
    struct gpiod_edge_event_buffer *events;
};

static int all_digits(const char *s)
{
    for (; *s; s++)
        if (*s < '0' || *s > '9')
            return 0;
    return 1;
}

static int only_chips(const struct dirent *d) { return strncmp(d->d_name, "gpiochip", 8) == 0; }

/* The chip under dir whose label is label, in name order as 1.6 scans, or
 * NULL. A chip that cannot be opened is passed over (1.6 gave up on every
 * label then); *why keeps the first such reason. */
static struct gpiod_chip *open_by_label(const char *dir, const char *label, int *why)
{
    struct dirent **names;
    int n = scandir(dir, &names, only_chips, alphasort);
    if (n < 0)
        return NULL;
    struct gpiod_chip *found = NULL;
    for (int k = 0; k < n; k++) {
        char path[512];
        int len = snprintf(path, sizeof path, "%s/%s", dir, names[k]->d_name);
        if (found == NULL && len > 0 && (size_t)len < sizeof path && gpiod_is_gpiochip_device(path)) {
            struct gpiod_chip *chip = gpiod_chip_open(path);
            struct gpiod_chip_info *info = chip != NULL ? gpiod_chip_get_info(chip) : NULL;
            if (chip == NULL && *why == 0)
                *why = errno;
            if (info != NULL && strcmp(gpiod_chip_info_get_label(info), label) == 0)
                found = chip;
            if (info != NULL)
                gpiod_chip_info_free(info);
            if (chip != NULL && found != chip)
                gpiod_chip_close(chip);
        }
        free(names[k]);
    }
    free(names);
    return found;
}

/* 1.6's rules: a number is /dev/gpiochipN; otherwise a label, then a path
 * when it starts with /dev/, else a name under /dev. */
static struct gpiod_chip *lookup(const char *descr, const char *dir)
{
    char path[512];
    size_t dir_len = strlen(dir);
    int why = 0, len;
    if (all_digits(descr)) {
        len = snprintf(path, sizeof path, "%s/gpiochip%lu", dir, strtoul(descr, NULL, 10)); /* "04" is 4 */
    } else {
        struct gpiod_chip *chip = open_by_label(dir, descr, &why);
        if (chip != NULL)
            return chip;
        if (strncmp(descr, dir, dir_len) == 0 && descr[dir_len] == '/')
            len = snprintf(path, sizeof path, "%s", descr);
        else
            len = snprintf(path, sizeof path, "%s/%s", dir, descr);
    }
    if (len < 0 || (size_t)len >= sizeof path) {
        errno = ENAMETOOLONG;
        return NULL;
    }
    struct gpiod_chip *chip = gpiod_chip_open(path);
    /* "No such file" hides the real reason when a chip was there but could
     * not be opened (most often: not in the 'gpio' group). */
    if (chip == NULL && errno == ENOENT && why != 0)
        errno = why;
    return chip;
}

struct dc_gpiod_lib *dc_gpiod_lib_open(const char *descr, const char *dev_dir)
{
    struct dc_gpiod_lib *lib = calloc(1, sizeof *lib);
    if (lib == NULL)
        return NULL;
    lib->chip = lookup(descr, dev_dir != NULL ? dev_dir : "/dev");
    struct gpiod_chip_info *info = lib->chip != NULL ? gpiod_chip_get_info(lib->chip) : NULL;
    if (info == NULL) {
        int e = errno;
        if (lib->chip != NULL)
            gpiod_chip_close(lib->chip);
        free(lib);
        errno = e;
        return NULL;
    }
    lib->num_lines = (unsigned)gpiod_chip_info_get_num_lines(info);
    gpiod_chip_info_free(info);
    return lib;
}

void dc_gpiod_lib_close(struct dc_gpiod_lib *lib)
{
    for (int k = 0; k < DC_GPIOD_ROLES; k++)
        if (lib->requests[k] != NULL)
            gpiod_line_request_release(lib->requests[k]);
    if (lib->events != NULL)
        gpiod_edge_event_buffer_free(lib->events);
    gpiod_chip_close(lib->chip);
    free(lib);
}

unsigned dc_gpiod_lib_num_lines(struct dc_gpiod_lib *lib) { return lib->num_lines; }

int dc_gpiod_lib_find(struct dc_gpiod_lib *lib, const char *name, unsigned *offset)
{
    int k = gpiod_chip_get_line_offset_from_name(lib->chip, name);
    if (k < 0)
        return -1;
    *offset = (unsigned)k;
    return 0;
}

static enum gpiod_line_bias bias_of(dc_gpiod_bias bias)
{
    switch (bias) {
    case DC_GPIOD_BIAS_DISABLED:
        return GPIOD_LINE_BIAS_DISABLED;
    case DC_GPIOD_BIAS_PULL_UP:
        return GPIOD_LINE_BIAS_PULL_UP;
    case DC_GPIOD_BIAS_PULL_DOWN:
        return GPIOD_LINE_BIAS_PULL_DOWN;
    default:
        return GPIOD_LINE_BIAS_AS_IS;
    }
}

/* One line's request with debounce_us (0: none), or NULL with errno. */
static struct gpiod_line_request *request(struct gpiod_chip *chip, unsigned offset, const dc_gpiod_request *rq,
                                          unsigned long debounce_us)
{
    struct gpiod_line_settings *s = gpiod_line_settings_new();
    struct gpiod_line_config *lc = gpiod_line_config_new();
    struct gpiod_request_config *rc = gpiod_request_config_new();
    struct gpiod_line_request *req = NULL;
    int ok = s != NULL && lc != NULL && rc != NULL;
    if (ok && rq->use == DC_GPIOD_RISING_EDGES)
        ok = gpiod_line_settings_set_direction(s, GPIOD_LINE_DIRECTION_INPUT) == 0 &&
             gpiod_line_settings_set_edge_detection(s, GPIOD_LINE_EDGE_RISING) == 0;
    else if (ok && rq->use == DC_GPIOD_OUTPUT_LOW)
        ok = gpiod_line_settings_set_direction(s, GPIOD_LINE_DIRECTION_OUTPUT) == 0 &&
             gpiod_line_settings_set_output_value(s, GPIOD_LINE_VALUE_INACTIVE) == 0;
    else if (ok)
        ok = gpiod_line_settings_set_direction(s, GPIOD_LINE_DIRECTION_INPUT) == 0;
    if (ok) {
        gpiod_line_settings_set_active_low(s, rq->active_low != 0);
        gpiod_line_settings_set_debounce_period_us(s, debounce_us);
        ok = gpiod_line_settings_set_bias(s, bias_of(rq->bias)) == 0 &&
             gpiod_line_config_add_line_settings(lc, &offset, 1, s) == 0;
    }
    if (ok) {
        gpiod_request_config_set_consumer(rc, DC_GPIOD_CONSUMER);
        if (rq->use == DC_GPIOD_RISING_EDGES)
            gpiod_request_config_set_event_buffer_size(rc, EVENT_QUEUE);
        req = gpiod_chip_request_lines(chip, rc, lc);
    } else if (errno == 0) {
        errno = ENOMEM;
    }
    int e = errno;
    gpiod_request_config_free(rc);
    gpiod_line_config_free(lc);
    gpiod_line_settings_free(s);
    errno = e;
    return req;
}

/* What the kernel says it debounces the line by (0 when it cannot tell). */
static uint32_t kernel_debounce(struct gpiod_chip *chip, unsigned offset)
{
    struct gpiod_line_info *info = gpiod_chip_get_line_info(chip, offset);
    if (info == NULL)
        return 0;
    unsigned long us = gpiod_line_info_is_debounced(info) ? gpiod_line_info_get_debounce_period_us(info) : 0;
    gpiod_line_info_free(info);
    return us > UINT32_MAX ? UINT32_MAX : (uint32_t)us;
}

int dc_gpiod_lib_request(struct dc_gpiod_lib *lib, dc_gpiod_role role, unsigned offset, const dc_gpiod_request *rq,
                         uint32_t *kernel_debounce_us)
{
    *kernel_debounce_us = 0;
    errno = 0;
    struct gpiod_line_request *req = request(lib->chip, offset, rq, rq->debounce_us);
    /* A chip that cannot debounce this line (no interrupt for the kernel's
     * own debounce, a period the hardware refuses) still gives edges, which
     * the software rule debounces. A busy line stays busy: no retry. */
    if (req == NULL && rq->debounce_us != 0 && errno != EBUSY) {
        errno = 0;
        req = request(lib->chip, offset, rq, 0);
    }
    if (req == NULL)
        return -1;
    if (rq->use == DC_GPIOD_RISING_EDGES) {
        lib->events = gpiod_edge_event_buffer_new(EVENT_BATCH);
        if (lib->events == NULL) {
            gpiod_line_request_release(req);
            errno = ENOMEM;
            return -1;
        }
        if (rq->debounce_us != 0)
            *kernel_debounce_us = kernel_debounce(lib->chip, offset);
    }
    lib->requests[role] = req;
    lib->offsets[role] = offset;
    return 0;
}

int dc_gpiod_lib_read_edges(struct dc_gpiod_lib *lib, uint64_t *ts_ns, int cap, int *rising)
{
    struct gpiod_line_request *req = lib->requests[DC_GPIOD_TRIGGER];
    *rising = 0;
    if (req == NULL || gpiod_line_request_wait_edge_events(req, 0) != 1)
        return 0;
    int n = gpiod_line_request_read_edge_events(req, lib->events, (size_t)(cap < EVENT_BATCH ? cap : EVENT_BATCH));
    for (int k = 0; k < n; k++) {
        struct gpiod_edge_event *ev = gpiod_edge_event_buffer_get_event(lib->events, (unsigned long)k);
        if (ev != NULL && gpiod_edge_event_get_event_type(ev) == GPIOD_EDGE_EVENT_RISING_EDGE)
            ts_ns[(*rising)++] = gpiod_edge_event_get_timestamp_ns(ev);
    }
    return n < 0 ? 0 : n;
}

int dc_gpiod_lib_get(struct dc_gpiod_lib *lib, dc_gpiod_role role)
{
    if (lib->requests[role] == NULL)
        return 0;
    enum gpiod_line_value v = gpiod_line_request_get_value(lib->requests[role], lib->offsets[role]);
    return v == GPIOD_LINE_VALUE_ERROR ? -1 : v == GPIOD_LINE_VALUE_ACTIVE;
}

void dc_gpiod_lib_set(struct dc_gpiod_lib *lib, dc_gpiod_role role, int value)
{
    if (lib->requests[role] != NULL)
        gpiod_line_request_set_value(lib->requests[role], lib->offsets[role],
                                     value ? GPIOD_LINE_VALUE_ACTIVE : GPIOD_LINE_VALUE_INACTIVE);
}
