/* Clock HAL: a monotonic microsecond time base for timestamps and rates. */
#ifndef DC_HAL_CLOCK_H
#define DC_HAL_CLOCK_H

#include <stdint.h>

typedef struct {
    void *ctx;
    uint64_t (*now_us)(void *ctx); /* monotonic, from an arbitrary origin */
} dc_clock;

/* POSIX CLOCK_MONOTONIC (firmware/hal/clock_monotonic.c), the clock of both
 * camera programs. */
dc_clock dc_monotonic_clock(void);

#endif
