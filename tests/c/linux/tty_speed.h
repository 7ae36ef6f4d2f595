/* A tty's line speed as the kernel holds it (tests only; tty_speed.c). */
#ifndef DC_TEST_TTY_SPEED_H
#define DC_TEST_TTY_SPEED_H

#include <stdint.h>

typedef struct {
    uint32_t ispeed, ospeed; /* bits per second */
    int any_rate;            /* 1: set by number (BOTHER), not by a Bxxx constant */
} dc_test_speed;

/* 0, or -1 when the kernel refuses TCGETS2 (errno says why). */
int dc_test_tty_speed(int fd, dc_test_speed *out);

#endif
