/* The camera's output queue. Answers are kept in order and never dropped
 * while they fit; DOTS are latest-wins: a new one replaces a DOTS the link
 * has not started on, and the replaced one is counted as dropped. Frames
 * go out whole (never interleaved), through non-blocking writes. */
#ifndef DC_APP_OUTBOX_H
#define DC_APP_OUTBOX_H

#include <stddef.h>
#include <stdint.h>

#include "firmware/hal/link.h"

typedef struct {
    uint8_t *reply; /* queued answer frames, sent from reply_sent to reply_len */
    size_t reply_cap, reply_len, reply_sent;
    uint8_t *dots[2]; /* one DOTS in flight, one waiting */
    size_t dots_cap, dots_len[2], dots_sent;
    int inflight; /* -1, 0, 1 */
    int pending;  /* -1, 0, 1 */
    uint32_t dots_dropped;
    uint32_t replies_dropped;
    uint32_t write_errors;
} dc_outbox;

void dc_outbox_init(dc_outbox *o, uint8_t *reply, size_t reply_cap, uint8_t *dots0, uint8_t *dots1, size_t dots_cap);

/* Space for a reply frame of up to n bytes at the end of the queue, or NULL
 * when even a compacted queue has no room (the reply is then dropped). */
uint8_t *dc_outbox_reply_space(dc_outbox *o, size_t n);
void dc_outbox_reply_commit(dc_outbox *o, size_t n);

/* The buffer for the next DOTS frame (dots_cap bytes); commit queues it. */
uint8_t *dc_outbox_dots_space(dc_outbox *o);
void dc_outbox_dots_commit(dc_outbox *o, size_t n);

/* Writes as much as the link takes now. Returns 1 when output remains. */
int dc_outbox_pump(dc_outbox *o, const dc_link *link);

#endif
