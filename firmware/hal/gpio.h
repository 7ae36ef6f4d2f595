/* GPIO HAL: the hardware trigger input and the write-protect line. */
#ifndef DC_HAL_GPIO_H
#define DC_HAL_GPIO_H

#include <stdint.h>

typedef struct {
    void *ctx;
    /* Rising trigger edges since start; counted by the HAL so that none is
     * lost between two polls (the app detects once per new edge). */
    uint32_t (*trigger_edges)(void *ctx);
    /* 1 while the write-protect line is asserted (the store must not be
     * written), 0 otherwise. */
    int (*write_protected)(void *ctx);
} dc_gpio;

#endif
