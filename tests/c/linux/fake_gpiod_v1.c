/* The libgpiod 1.6 calls gpio_gpiod_v1.c makes, over the fake chips of
 * fake_gpiod.h, linked in place of libgpiod. gpiod_chip_open_lookup follows
 * 1.6's own rules with fake_gpiod_dir standing for /dev: a number is
 * gpiochipN; otherwise a label (the scan of every chip gives up when any
 * chip cannot be opened, as 1.6's chip iterator does), then a path when it
 * starts with the folder, else a name in it. */
#include <errno.h>
#include <gpiod.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "tests/c/linux/fake_gpiod.h"

struct gpiod_chip {
    fake_gpiod_chip *fake;
};
struct gpiod_line {
    fake_gpiod_chip *chip;
    unsigned offset;
};
static struct gpiod_chip chip_handles[FAKE_GPIOD_CHIPS];
static struct gpiod_line line_handles[FAKE_GPIOD_CHIPS][FAKE_GPIOD_LINES];

static struct gpiod_chip *open_path(const char *path)
{
    fake_gpiod_chip *c = fake_gpiod_chip_at(path);
    if (c == NULL) {
        errno = ENOENT;
        return NULL;
    }
    if (c->open_errno != 0) {
        errno = c->open_errno;
        return NULL;
    }
    int k = (int)(c - fake_chips);
    chip_handles[k].fake = c;
    c->open++;
    fake_gpiod_objects++;
    return &chip_handles[k];
}

static struct gpiod_chip *open_name(const char *name)
{
    char path[160];
    snprintf(path, sizeof path, "%s/%s", fake_gpiod_dir, name);
    return open_path(path);
}

void gpiod_chip_close(struct gpiod_chip *chip)
{
    chip->fake->open--;
    fake_gpiod_objects--;
}

static struct gpiod_chip *open_label(const char *label)
{
    struct gpiod_chip *opened[FAKE_GPIOD_CHIPS] = {NULL};
    struct gpiod_chip *found = NULL;
    int n = 0, failed = 0;
    for (int k = 0; k < FAKE_GPIOD_CHIPS && fake_chips[k].name != NULL; k++) {
        opened[n] = open_name(fake_chips[k].name);
        if (opened[n] == NULL)
            failed = 1;
        else
            n++;
    }
    for (int k = 0; k < n; k++)
        if (!failed && found == NULL && strcmp(opened[k]->fake->label, label) == 0)
            found = opened[k];
        else
            gpiod_chip_close(opened[k]);
    if (found == NULL && !failed)
        errno = ENOENT;
    return found;
}

struct gpiod_chip *gpiod_chip_open_lookup(const char *descr)
{
    size_t n = strlen(descr), dir = strlen(fake_gpiod_dir);
    if (strspn(descr, "0123456789") == n) {
        char name[32];
        snprintf(name, sizeof name, "gpiochip%lu", strtoul(descr, NULL, 10));
        return open_name(name);
    }
    struct gpiod_chip *chip = open_label(descr);
    if (chip != NULL)
        return chip;
    return strncmp(descr, fake_gpiod_dir, dir) == 0 && descr[dir] == '/' ? open_path(descr) : open_name(descr);
}

unsigned int gpiod_chip_num_lines(struct gpiod_chip *chip) { return (unsigned)chip->fake->num_lines; }

struct gpiod_line *gpiod_chip_get_line(struct gpiod_chip *chip, unsigned int offset)
{
    if (offset >= (unsigned)chip->fake->num_lines) {
        errno = EINVAL;
        return NULL;
    }
    struct gpiod_line *l = &line_handles[chip->fake - fake_chips][offset];
    l->chip = chip->fake;
    l->offset = offset;
    return l;
}

struct gpiod_line *gpiod_chip_find_line(struct gpiod_chip *chip, const char *name)
{
    for (int k = 0; k < chip->fake->num_lines; k++)
        if (chip->fake->lines[k].name != NULL && strcmp(chip->fake->lines[k].name, name) == 0)
            return gpiod_chip_get_line(chip, (unsigned)k);
    errno = ENOENT;
    return NULL;
}

unsigned int gpiod_line_offset(struct gpiod_line *line) { return line->offset; }

static fake_gpiod_line *fake_of(struct gpiod_line *line) { return &line->chip->lines[line->offset]; }

static int request(struct gpiod_line *line, fake_gpiod_use use, const char *consumer, int flags)
{
    fake_gpiod_line *l = fake_of(line);
    if (fake_gpiod_take(l, use, consumer) != 0)
        return -1;
    l->rising_only = use == FAKE_EDGES;
    l->active_low = (flags & GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW) != 0;
    l->bias = (flags & GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP)     ? FAKE_BIAS_PULL_UP
              : (flags & GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_DOWN) ? FAKE_BIAS_PULL_DOWN
              : (flags & GPIOD_LINE_REQUEST_FLAG_BIAS_DISABLE)   ? FAKE_BIAS_DISABLED
                                                                 : FAKE_BIAS_AS_IS;
    l->debounce_us = 0; /* the v1 uAPI has no debounce */
    return 0;
}

int gpiod_line_request_rising_edge_events_flags(struct gpiod_line *line, const char *consumer, int flags)
{
    return request(line, FAKE_EDGES, consumer, flags);
}

int gpiod_line_request_output_flags(struct gpiod_line *line, const char *consumer, int flags, int default_val)
{
    if (request(line, FAKE_OUTPUT, consumer, flags) != 0)
        return -1;
    fake_of(line)->level = (default_val != 0) ^ fake_of(line)->active_low;
    return 0;
}

int gpiod_line_request_input_flags(struct gpiod_line *line, const char *consumer, int flags)
{
    return request(line, FAKE_INPUT, consumer, flags);
}

void gpiod_line_release(struct gpiod_line *line) { fake_of(line)->use = FAKE_FREE; }

int gpiod_line_event_wait(struct gpiod_line *line, const struct timespec *timeout)
{
    return fake_gpiod_poll_events(fake_of(line), timeout == NULL || timeout->tv_sec != 0 || timeout->tv_nsec != 0);
}

int gpiod_line_event_read(struct gpiod_line *line, struct gpiod_line_event *event)
{
    fake_gpiod_line *l = fake_of(line);
    if (l->use != FAKE_EDGES || l->events_fail || l->next_event >= l->events) {
        errno = l->events_fail ? EIO : EAGAIN;
        return -1;
    }
    uint64_t t = l->event_ns[l->next_event];
    event->ts.tv_sec = (time_t)(t / 1000000000u);
    event->ts.tv_nsec = (long)(t % 1000000000u);
    event->event_type = l->event_rising[l->next_event++] ? GPIOD_LINE_EVENT_RISING_EDGE : GPIOD_LINE_EVENT_FALLING_EDGE;
    return 0;
}

int gpiod_line_get_value(struct gpiod_line *line)
{
    fake_gpiod_line *l = fake_of(line);
    if (l->use == FAKE_FREE || l->value_fails) {
        errno = EIO;
        return -1;
    }
    return l->level ^ l->active_low;
}

int gpiod_line_set_value(struct gpiod_line *line, int value)
{
    fake_gpiod_line *l = fake_of(line);
    if (l->use != FAKE_OUTPUT) {
        errno = EPERM;
        return -1;
    }
    l->level = (value != 0) ^ l->active_low;
    return 0;
}
