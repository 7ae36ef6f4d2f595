/* The libgpiod 2.x calls gpio_gpiod_v2.c makes, over the fake chips of
 * fake_gpiod.h, linked in place of libgpiod. It checks what the kernel
 * would refuse (a line out of range, edges on an output, a debounce a chip
 * cannot do, a busy line) and what libgpiod would: a blocking wait (the fake
 * never waits), objects used after their chip closed. Every object it hands
 * out is counted in fake_gpiod_objects until freed. */
#include <errno.h>
#include <gpiod.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "tests/c/linux/fake_gpiod.h"

struct gpiod_chip {
    fake_gpiod_chip *fake;
};
struct gpiod_chip_info {
    fake_gpiod_chip *fake;
};
struct gpiod_line_info {
    fake_gpiod_line *line;
};
struct gpiod_line_settings {
    enum gpiod_line_direction direction;
    enum gpiod_line_edge edge;
    enum gpiod_line_bias bias;
    bool active_low;
    unsigned long debounce_us;
    enum gpiod_line_value output;
};
struct gpiod_line_config {
    unsigned offsets[FAKE_GPIOD_LINES];
    struct gpiod_line_settings settings[FAKE_GPIOD_LINES];
    size_t n;
};
struct gpiod_request_config {
    char consumer[32];
    size_t event_buffer_size;
};
struct gpiod_line_request {
    struct gpiod_chip *chip;
    fake_gpiod_line *lines[FAKE_GPIOD_LINES];
    unsigned offsets[FAKE_GPIOD_LINES];
    size_t n;
};
struct gpiod_edge_event {
    enum gpiod_edge_event_type type;
    uint64_t ts_ns;
};
struct gpiod_edge_event_buffer {
    size_t capacity, n;
    struct gpiod_edge_event events[];
};

static void *object(size_t size)
{
    void *p = calloc(1, size);
    if (p == NULL)
        errno = ENOMEM;
    else
        fake_gpiod_objects++;
    return p;
}

static void release(void *p)
{
    if (p != NULL) {
        fake_gpiod_objects--;
        free(p);
    }
}

bool gpiod_is_gpiochip_device(const char *path) { return fake_gpiod_chip_at(path) != NULL; }

/* A file that is there but no chip (gpiochip-notes) is refused as libgpiod
 * refuses a file that is no GPIO character device. */
struct gpiod_chip *gpiod_chip_open(const char *path)
{
    fake_gpiod_chip *c = fake_gpiod_chip_at(path);
    if (c == NULL || c->open_errno != 0) {
        errno = c != NULL ? c->open_errno : access(path, F_OK) == 0 ? ENOTTY : ENOENT;
        return NULL;
    }
    struct gpiod_chip *chip = object(sizeof *chip);
    if (chip != NULL) {
        chip->fake = c;
        c->open++;
    }
    return chip;
}

void gpiod_chip_close(struct gpiod_chip *chip)
{
    if (chip != NULL) {
        chip->fake->open--;
        release(chip);
    }
}

struct gpiod_chip_info *gpiod_chip_get_info(struct gpiod_chip *chip)
{
    struct gpiod_chip_info *info = object(sizeof *info);
    if (info != NULL)
        info->fake = chip->fake;
    return info;
}

void gpiod_chip_info_free(struct gpiod_chip_info *info) { release(info); }
const char *gpiod_chip_info_get_name(struct gpiod_chip_info *info) { return info->fake->name; }
const char *gpiod_chip_info_get_label(struct gpiod_chip_info *info) { return info->fake->label; }
size_t gpiod_chip_info_get_num_lines(struct gpiod_chip_info *info) { return (size_t)info->fake->num_lines; }

int gpiod_chip_get_line_offset_from_name(struct gpiod_chip *chip, const char *name)
{
    for (int k = 0; k < chip->fake->num_lines; k++)
        if (chip->fake->lines[k].name != NULL && strcmp(chip->fake->lines[k].name, name) == 0)
            return k;
    errno = ENOENT;
    return -1;
}

struct gpiod_line_info *gpiod_chip_get_line_info(struct gpiod_chip *chip, unsigned int offset)
{
    if (offset >= (unsigned)chip->fake->num_lines) {
        errno = EINVAL;
        return NULL;
    }
    struct gpiod_line_info *info = object(sizeof *info);
    if (info != NULL)
        info->line = &chip->fake->lines[offset];
    return info;
}

void gpiod_line_info_free(struct gpiod_line_info *info) { release(info); }
bool gpiod_line_info_is_debounced(struct gpiod_line_info *info) { return info->line->debounce_us != 0; }
unsigned long gpiod_line_info_get_debounce_period_us(struct gpiod_line_info *info) { return info->line->debounce_us; }

/* Defaults as libgpiod's: as-is everything, no edges, no debounce. */
struct gpiod_line_settings *gpiod_line_settings_new(void)
{
    struct gpiod_line_settings *s = object(sizeof *s);
    if (s != NULL) {
        s->direction = GPIOD_LINE_DIRECTION_AS_IS;
        s->edge = GPIOD_LINE_EDGE_NONE;
        s->bias = GPIOD_LINE_BIAS_AS_IS;
        s->output = GPIOD_LINE_VALUE_INACTIVE;
    }
    return s;
}

void gpiod_line_settings_free(struct gpiod_line_settings *settings) { release(settings); }

static int bad_value(void)
{
    errno = EINVAL;
    return -1;
}

int gpiod_line_settings_set_direction(struct gpiod_line_settings *s, enum gpiod_line_direction d)
{
    if (d < GPIOD_LINE_DIRECTION_AS_IS || d > GPIOD_LINE_DIRECTION_OUTPUT)
        return bad_value();
    s->direction = d;
    return 0;
}

int gpiod_line_settings_set_edge_detection(struct gpiod_line_settings *s, enum gpiod_line_edge edge)
{
    if (edge < GPIOD_LINE_EDGE_NONE || edge > GPIOD_LINE_EDGE_BOTH)
        return bad_value();
    s->edge = edge;
    return 0;
}

int gpiod_line_settings_set_bias(struct gpiod_line_settings *s, enum gpiod_line_bias bias)
{
    /* UNKNOWN is something line info reports, never a setting. */
    if (bias < GPIOD_LINE_BIAS_AS_IS || bias > GPIOD_LINE_BIAS_PULL_DOWN || bias == GPIOD_LINE_BIAS_UNKNOWN)
        return bad_value();
    s->bias = bias;
    return 0;
}

void gpiod_line_settings_set_active_low(struct gpiod_line_settings *s, bool active_low) { s->active_low = active_low; }
void gpiod_line_settings_set_debounce_period_us(struct gpiod_line_settings *s, unsigned long period)
{
    s->debounce_us = period;
}

int gpiod_line_settings_set_output_value(struct gpiod_line_settings *s, enum gpiod_line_value value)
{
    if (value != GPIOD_LINE_VALUE_INACTIVE && value != GPIOD_LINE_VALUE_ACTIVE)
        return bad_value();
    s->output = value;
    return 0;
}

struct gpiod_line_config *gpiod_line_config_new(void) { return object(sizeof(struct gpiod_line_config)); }
void gpiod_line_config_free(struct gpiod_line_config *config) { release(config); }

int gpiod_line_config_add_line_settings(struct gpiod_line_config *config, const unsigned int *offsets,
                                        size_t num_offsets, struct gpiod_line_settings *settings)
{
    if (num_offsets == 0 || config->n + num_offsets > FAKE_GPIOD_LINES)
        return bad_value();
    for (size_t k = 0; k < num_offsets; k++) {
        config->offsets[config->n] = offsets[k];
        config->settings[config->n++] = *settings; /* a copy, as libgpiod keeps */
    }
    return 0;
}

struct gpiod_request_config *gpiod_request_config_new(void) { return object(sizeof(struct gpiod_request_config)); }
void gpiod_request_config_free(struct gpiod_request_config *config) { release(config); }

void gpiod_request_config_set_consumer(struct gpiod_request_config *config, const char *consumer)
{
    strncpy(config->consumer, consumer, sizeof config->consumer - 1);
}

void gpiod_request_config_set_event_buffer_size(struct gpiod_request_config *config, size_t size)
{
    config->event_buffer_size = size;
}

static fake_gpiod_bias bias_of(enum gpiod_line_bias b)
{
    return b == GPIOD_LINE_BIAS_PULL_UP     ? FAKE_BIAS_PULL_UP
           : b == GPIOD_LINE_BIAS_PULL_DOWN ? FAKE_BIAS_PULL_DOWN
           : b == GPIOD_LINE_BIAS_DISABLED  ? FAKE_BIAS_DISABLED
                                            : FAKE_BIAS_AS_IS;
}

/* Checks the whole request first, as the kernel does, then takes it. */
struct gpiod_line_request *gpiod_chip_request_lines(struct gpiod_chip *chip, struct gpiod_request_config *req_cfg,
                                                    struct gpiod_line_config *line_cfg)
{
    fake_gpiod_chip *c = chip->fake;
    if (c->open <= 0 || line_cfg == NULL || line_cfg->n == 0) {
        errno = c->open <= 0 ? EBADF : EINVAL;
        return NULL;
    }
    for (size_t k = 0; k < line_cfg->n; k++) {
        const struct gpiod_line_settings *s = &line_cfg->settings[k];
        int output = s->direction == GPIOD_LINE_DIRECTION_OUTPUT;
        if (line_cfg->offsets[k] >= (unsigned)c->num_lines || (output && (s->edge != GPIOD_LINE_EDGE_NONE ||
                                                                           s->debounce_us != 0))) {
            errno = EINVAL;
            return NULL;
        }
        fake_gpiod_line *l = &c->lines[line_cfg->offsets[k]];
        if (l->busy || l->use != FAKE_FREE) {
            errno = EBUSY;
            return NULL;
        }
        if (s->debounce_us != 0 && c->debounce == FAKE_DEBOUNCE_REFUSED) {
            errno = ENXIO;
            return NULL;
        }
    }
    struct gpiod_line_request *req = object(sizeof *req);
    if (req == NULL)
        return NULL;
    req->chip = chip;
    for (size_t k = 0; k < line_cfg->n; k++) {
        const struct gpiod_line_settings *s = &line_cfg->settings[k];
        fake_gpiod_line *l = &c->lines[line_cfg->offsets[k]];
        fake_gpiod_use use = s->edge != GPIOD_LINE_EDGE_NONE                ? FAKE_EDGES
                             : s->direction == GPIOD_LINE_DIRECTION_OUTPUT ? FAKE_OUTPUT
                                                                           : FAKE_INPUT;
        fake_gpiod_take(l, use, req_cfg != NULL ? req_cfg->consumer : "?");
        l->rising_only = s->edge == GPIOD_LINE_EDGE_RISING;
        l->active_low = s->active_low;
        l->bias = bias_of(s->bias);
        l->debounce_us = c->debounce == FAKE_DEBOUNCE_APPLIED ? (uint32_t)s->debounce_us : 0;
        if (use == FAKE_OUTPUT)
            l->level = (s->output == GPIOD_LINE_VALUE_ACTIVE) ^ l->active_low;
        req->lines[k] = l;
        req->offsets[k] = line_cfg->offsets[k];
    }
    req->n = line_cfg->n;
    return req;
}

void gpiod_line_request_release(struct gpiod_line_request *request)
{
    for (size_t k = 0; k < request->n; k++) {
        request->lines[k]->use = FAKE_FREE;
        request->lines[k]->debounce_us = 0;
    }
    release(request);
}

static fake_gpiod_line *line_of(struct gpiod_line_request *request, unsigned offset)
{
    for (size_t k = 0; k < request->n; k++)
        if (request->offsets[k] == offset)
            return request->lines[k];
    errno = EINVAL;
    return NULL;
}

enum gpiod_line_value gpiod_line_request_get_value(struct gpiod_line_request *request, unsigned int offset)
{
    fake_gpiod_line *l = line_of(request, offset);
    if (l == NULL || l->value_fails) {
        if (l != NULL)
            errno = EIO;
        return GPIOD_LINE_VALUE_ERROR;
    }
    return (l->level ^ l->active_low) ? GPIOD_LINE_VALUE_ACTIVE : GPIOD_LINE_VALUE_INACTIVE;
}

int gpiod_line_request_set_value(struct gpiod_line_request *request, unsigned int offset,
                                 enum gpiod_line_value value)
{
    fake_gpiod_line *l = line_of(request, offset);
    if (l == NULL || l->use != FAKE_OUTPUT) {
        errno = l == NULL ? EINVAL : EPERM;
        return -1;
    }
    l->level = (value == GPIOD_LINE_VALUE_ACTIVE) ^ l->active_low;
    return 0;
}

static fake_gpiod_line *edge_line(struct gpiod_line_request *request)
{
    for (size_t k = 0; k < request->n; k++)
        if (request->lines[k]->use == FAKE_EDGES)
            return request->lines[k];
    return NULL;
}

int gpiod_line_request_wait_edge_events(struct gpiod_line_request *request, int64_t timeout_ns)
{
    return fake_gpiod_poll_events(edge_line(request), timeout_ns != 0);
}

/* Like the kernel's read(): whatever is queued, up to max_events; the real
 * read would block on an empty queue, the fake says EAGAIN. */
int gpiod_line_request_read_edge_events(struct gpiod_line_request *request, struct gpiod_edge_event_buffer *buffer,
                                        size_t max_events)
{
    fake_gpiod_line *l = edge_line(request);
    if (l == NULL || buffer == NULL) {
        errno = EINVAL;
        return -1;
    }
    if (l->events_fail || l->next_event >= l->events) {
        errno = l->events_fail ? EIO : EAGAIN;
        return -1;
    }
    if (max_events > buffer->capacity)
        max_events = buffer->capacity;
    buffer->n = 0;
    while (buffer->n < max_events && l->next_event < l->events) {
        struct gpiod_edge_event *ev = &buffer->events[buffer->n++];
        ev->ts_ns = l->event_ns[l->next_event];
        ev->type = l->event_rising[l->next_event++] ? GPIOD_EDGE_EVENT_RISING_EDGE : GPIOD_EDGE_EVENT_FALLING_EDGE;
    }
    return (int)buffer->n;
}

struct gpiod_edge_event_buffer *gpiod_edge_event_buffer_new(size_t capacity)
{
    if (capacity == 0 || capacity > 1024) {
        errno = EINVAL;
        return NULL;
    }
    struct gpiod_edge_event_buffer *b = object(sizeof *b + capacity * sizeof b->events[0]);
    if (b != NULL)
        b->capacity = capacity;
    return b;
}

void gpiod_edge_event_buffer_free(struct gpiod_edge_event_buffer *buffer) { release(buffer); }

struct gpiod_edge_event *gpiod_edge_event_buffer_get_event(struct gpiod_edge_event_buffer *buffer,
                                                           unsigned long index)
{
    if (index >= buffer->n) {
        errno = EINVAL;
        return NULL;
    }
    return &buffer->events[index];
}

enum gpiod_edge_event_type gpiod_edge_event_get_event_type(struct gpiod_edge_event *event) { return event->type; }
uint64_t gpiod_edge_event_get_timestamp_ns(struct gpiod_edge_event *event) { return event->ts_ns; }
