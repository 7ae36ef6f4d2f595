/* A fake GPIO chip behind the libgpiod 1.6 calls that gpio_gpiod.c makes:
 * tests set line names, push edge events and input levels, and read back
 * what the backend requested and drove. */
#ifndef DC_TEST_FAKE_GPIOD_H
#define DC_TEST_FAKE_GPIOD_H

#include <stdint.h>

#define FAKE_GPIOD_LINES 8
#define FAKE_GPIOD_EVENTS 32

typedef enum { FAKE_FREE = 0, FAKE_EDGES, FAKE_OUTPUT, FAKE_INPUT } fake_gpiod_use;

typedef struct {
    const char *name;
    fake_gpiod_use use;
    int flags, value, busy;
    uint64_t event_ns[FAKE_GPIOD_EVENTS];
    int event_rising[FAKE_GPIOD_EVENTS];
    int events, next_event;
    int value_fails;
} fake_gpiod_line;

typedef struct {
    const char *label;     /* what gpiod_chip_open_lookup accepts */
    int open;
    fake_gpiod_line lines[FAKE_GPIOD_LINES];
} fake_gpiod_chip;

extern fake_gpiod_chip fake_chip;
void fake_gpiod_reset(const char *label, const char *const names[FAKE_GPIOD_LINES]);
void fake_gpiod_push_event(int offset, uint64_t t_ns, int rising);

#endif
