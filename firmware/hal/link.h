/* Link HAL: the byte stream to the host (serial, USB ACM, pty). Never
 * blocks: the app must go on detecting whatever the host does. */
#ifndef DC_HAL_LINK_H
#define DC_HAL_LINK_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    void *ctx;
    /* Up to cap bytes that have arrived; returns the count (0: none now), or
     * -1 on a link error (host gone; the link stays usable for a reconnect). */
    int32_t (*read)(void *ctx, uint8_t *buf, size_t cap);
    /* Queues up to len bytes without waiting; returns the count accepted
     * (0 when the host is not reading), or -1 on a link error. */
    int32_t (*write)(void *ctx, const uint8_t *buf, size_t len);
    /* Sleeps until bytes arrive, until the link can take more output (when
     * want_write), or until timeout_us passes, whichever is first. */
    void (*wait)(void *ctx, uint32_t timeout_us, int want_write);
} dc_link;

#endif
