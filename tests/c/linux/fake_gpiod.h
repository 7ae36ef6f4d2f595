/* Fake GPIO chips for the libgpiod back-end's tests: one model of chips
 * and lines (this file, fake_gpiod.c) behind both library generations'
 * calls (fake_gpiod_v1.c: the 1.6 API; fake_gpiod_v2.c: the 2.x API), so
 * one test list (test_gpiod.c) runs against either back-end. Tests add
 * chips and lines, inject faults and push edge events with chosen
 * timestamps, then read back what the back-end requested and drove. */
#ifndef DC_TEST_FAKE_GPIOD_H
#define DC_TEST_FAKE_GPIOD_H

#include <stdint.h>

#define FAKE_GPIOD_CHIPS 3
#define FAKE_GPIOD_LINES 8
#define FAKE_GPIOD_EVENTS 160

typedef enum { FAKE_FREE = 0, FAKE_EDGES, FAKE_OUTPUT, FAKE_INPUT } fake_gpiod_use;
typedef enum { FAKE_BIAS_AS_IS = 0, FAKE_BIAS_DISABLED, FAKE_BIAS_PULL_UP, FAKE_BIAS_PULL_DOWN } fake_gpiod_bias;
/* What a chip does with a request that asks for a debounce period: apply
 * it (the hardware, or the kernel's own debounce), refuse the request
 * (ENXIO: no interrupt for the kernel to debounce with), or take the
 * request and debounce nothing (line info then says so). */
typedef enum { FAKE_DEBOUNCE_APPLIED = 0, FAKE_DEBOUNCE_REFUSED, FAKE_DEBOUNCE_IGNORED } fake_gpiod_debounce;

typedef struct {
    const char *name; /* NULL: unnamed */
    /* What the back-end's request set (FAKE_FREE: not requested). */
    fake_gpiod_use use;
    int rising_only; /* edges: rising edges only asked for */
    int active_low;
    fake_gpiod_bias bias;
    uint32_t debounce_us; /* the debounce in effect */
    char consumer[32];
    int level; /* the pin's electrical level; a read gives level ^ active_low */
    /* Faults. */
    int busy;        /* another consumer holds the line: requests fail with EBUSY */
    int value_fails; /* reading the level fails with EIO */
    int events_fail; /* the event queue cannot be read (EIO) */
    /* The kernel's edge-event queue: event_ns[next_event..events). */
    uint64_t event_ns[FAKE_GPIOD_EVENTS];
    int event_rising[FAKE_GPIOD_EVENTS];
    int events, next_event;
} fake_gpiod_line;

typedef struct {
    const char *name;  /* device node name under fake_gpiod_dir, "gpiochip4"; NULL: no chip */
    const char *label; /* "pinctrl-rp1" */
    int num_lines;
    int open_errno; /* opening fails with this errno (EACCES), 0: opens */
    fake_gpiod_debounce debounce;
    int open; /* handles open now */
    fake_gpiod_line lines[FAKE_GPIOD_LINES];
} fake_gpiod_chip;

extern fake_gpiod_chip fake_chips[FAKE_GPIOD_CHIPS];
/* The folder the fake chips' device nodes are in (empty files, so the 2.x
 * back-end's scan of it finds them), made at the first reset. */
extern char fake_gpiod_dir[64];
/* Library objects (chips, settings, configs, requests, buffers, infos) the
 * back-end holds now: 0 once it has closed everything. */
extern int fake_gpiod_objects;

/* Removes every chip and empties fake_gpiod_dir but for one file that is
 * no chip ("gpiochip-notes"). */
void fake_gpiod_reset(void);
/* Adds a chip (in name order, as the lookup scans them) of lines named
 * names[0..num_lines), with its node in fake_gpiod_dir. */
fake_gpiod_chip *fake_gpiod_add_chip(const char *name, const char *label, int num_lines,
                                     const char *const names[FAKE_GPIOD_LINES]);
void fake_gpiod_push_event(fake_gpiod_line *line, uint64_t t_ns, int rising);
/* The chip whose node is at path (fake_gpiod_dir/NAME), or NULL. */
fake_gpiod_chip *fake_gpiod_chip_at(const char *path);
/* Takes line's request for use, or -1 with errno as the kernel sets it. */
int fake_gpiod_take(fake_gpiod_line *line, fake_gpiod_use use, const char *consumer);
/* A wait that returns at once, as both generations' waits do given a zero
 * timeout: 1 when an event is queued, 0 when none, -1 (EINVAL) when the
 * call could block or line is no edge line (a back-end bug, since the fake
 * never waits), -1 (EIO) when the queue cannot be read. */
int fake_gpiod_poll_events(fake_gpiod_line *line, int could_block);

#endif
