/* dc_monotonic_clock (clock.h): CLOCK_MONOTONIC in microseconds, the clock
 * of both camera programs (and V4L2's buffer time base). */
#include <time.h>

#include "firmware/hal/clock.h"

static uint64_t now_us(void *ctx)
{
    (void)ctx;
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

dc_clock dc_monotonic_clock(void)
{
    dc_clock c = {NULL, now_us};
    return c;
}
