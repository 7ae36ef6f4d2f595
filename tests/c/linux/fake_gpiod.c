#include <errno.h>
#include <gpiod.h>
#include <string.h>

#include "tests/c/linux/fake_gpiod.h"

fake_gpiod_chip fake_chip;
struct gpiod_chip {
    int unused;
};
struct gpiod_line {
    int offset;
};
static struct gpiod_chip the_chip;
static struct gpiod_line line_handles[FAKE_GPIOD_LINES];

void fake_gpiod_reset(const char *label, const char *const names[FAKE_GPIOD_LINES])
{
    memset(&fake_chip, 0, sizeof fake_chip);
    fake_chip.label = label;
    for (int k = 0; k < FAKE_GPIOD_LINES; k++) {
        fake_chip.lines[k].name = names[k];
        line_handles[k].offset = k;
    }
}

void fake_gpiod_push_event(int offset, uint64_t t_ns, int rising)
{
    fake_gpiod_line *l = &fake_chip.lines[offset];
    if (l->events < FAKE_GPIOD_EVENTS) {
        l->event_ns[l->events] = t_ns;
        l->event_rising[l->events++] = rising;
    }
}

struct gpiod_chip *gpiod_chip_open_lookup(const char *descr)
{
    if (fake_chip.label == NULL || strcmp(descr, fake_chip.label) != 0) {
        errno = ENOENT;
        return NULL;
    }
    fake_chip.open++;
    return &the_chip;
}

void gpiod_chip_close(struct gpiod_chip *chip)
{
    if (chip == &the_chip)
        fake_chip.open--;
}

struct gpiod_line *gpiod_chip_get_line(struct gpiod_chip *chip, unsigned int offset)
{
    if (chip != &the_chip || offset >= FAKE_GPIOD_LINES) {
        errno = EINVAL;
        return NULL;
    }
    return &line_handles[offset];
}

struct gpiod_line *gpiod_chip_find_line(struct gpiod_chip *chip, const char *name)
{
    for (int k = 0; chip == &the_chip && k < FAKE_GPIOD_LINES; k++)
        if (fake_chip.lines[k].name != NULL && strcmp(fake_chip.lines[k].name, name) == 0)
            return &line_handles[k];
    errno = ENOENT;
    return NULL;
}

static int request(struct gpiod_line *line, fake_gpiod_use use, int flags, int value)
{
    fake_gpiod_line *l = &fake_chip.lines[line->offset];
    if (l->busy || l->use != FAKE_FREE) {
        errno = EBUSY;
        return -1;
    }
    l->use = use;
    l->flags = flags;
    if (use == FAKE_OUTPUT)
        l->value = value;
    return 0;
}

int gpiod_line_request_rising_edge_events(struct gpiod_line *line, const char *consumer)
{
    (void)consumer;
    return request(line, FAKE_EDGES, 0, 0);
}

int gpiod_line_request_output(struct gpiod_line *line, const char *consumer, int default_val)
{
    (void)consumer;
    return request(line, FAKE_OUTPUT, 0, default_val);
}

int gpiod_line_request_input_flags(struct gpiod_line *line, const char *consumer, int flags)
{
    (void)consumer;
    return request(line, FAKE_INPUT, flags, 0);
}

void gpiod_line_release(struct gpiod_line *line) { fake_chip.lines[line->offset].use = FAKE_FREE; }

int gpiod_line_event_wait(struct gpiod_line *line, const struct timespec *timeout)
{
    (void)timeout; /* the fake never waits: events are there or not */
    fake_gpiod_line *l = &fake_chip.lines[line->offset];
    if (l->use != FAKE_EDGES) {
        errno = EPERM;
        return -1;
    }
    return l->next_event < l->events ? 1 : 0;
}

int gpiod_line_event_read(struct gpiod_line *line, struct gpiod_line_event *event)
{
    fake_gpiod_line *l = &fake_chip.lines[line->offset];
    if (l->use != FAKE_EDGES || l->next_event >= l->events) {
        errno = EAGAIN;
        return -1;
    }
    uint64_t t = l->event_ns[l->next_event];
    event->ts.tv_sec = (time_t)(t / 1000000000u);
    event->ts.tv_nsec = (long)(t % 1000000000u);
    event->event_type = l->event_rising[l->next_event++] ? GPIOD_LINE_EVENT_RISING_EDGE : GPIOD_LINE_EVENT_FALLING_EDGE;
    return 0;
}

/* Like the kernel, the request's active-low flag inverts what is read. */
int gpiod_line_get_value(struct gpiod_line *line)
{
    fake_gpiod_line *l = &fake_chip.lines[line->offset];
    if (l->use == FAKE_FREE || l->value_fails) {
        errno = EIO;
        return -1;
    }
    int v = l->value;
    return (l->flags & GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW) ? !v : v;
}

int gpiod_line_set_value(struct gpiod_line *line, int value)
{
    fake_gpiod_line *l = &fake_chip.lines[line->offset];
    if (l->use != FAKE_OUTPUT) {
        errno = EPERM;
        return -1;
    }
    l->value = value;
    return 0;
}
