/* The camera's output queue. Answers are kept in order and never dropped
 * while they fit; DOTS are latest-wins: a new one replaces a DOTS the link
 * has not started on, and the replaced one is counted as dropped. One
 * preview chunk comes last: it starts only when nothing else waits, and
 * until its first byte is out, answers and DOTS go before it. Frames go
 * out whole (never interleaved), through non-blocking writes. */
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
    uint8_t *chunk; /* one PREVIEW_CHUNK frame, sent from chunk_sent to chunk_len */
    size_t chunk_cap, chunk_len, chunk_sent;
    uint32_t dots_dropped;
    uint32_t replies_dropped;
    uint32_t write_errors;
} dc_outbox;

void dc_outbox_init(dc_outbox *o, uint8_t *reply, size_t reply_cap, uint8_t *dots0, uint8_t *dots1, size_t dots_cap);

/* Gives the outbox its preview chunk buffer (chunk_cap bytes; none: no previews). */
void dc_outbox_set_chunk_buffer(dc_outbox *o, uint8_t *chunk, size_t chunk_cap);

/* Space for a reply frame of up to n bytes at the end of the queue, or NULL
 * when even a compacted queue has no room (the reply is then dropped). */
uint8_t *dc_outbox_reply_space(dc_outbox *o, size_t n);
void dc_outbox_reply_commit(dc_outbox *o, size_t n);

/* The buffer for the next DOTS frame (dots_cap bytes); commit queues it. */
uint8_t *dc_outbox_dots_space(dc_outbox *o);
void dc_outbox_dots_commit(dc_outbox *o, size_t n);

/* The buffer for the next preview chunk frame (chunk_cap bytes), or NULL
 * while a chunk is still queued; commit queues it. */
uint8_t *dc_outbox_chunk_space(dc_outbox *o);
void dc_outbox_chunk_commit(dc_outbox *o, size_t n);
/* Forgets a queued chunk the link has not started on (1 if there was one). */
int dc_outbox_chunk_cancel(dc_outbox *o);

/* Writes as much as the link takes now. Returns 1 when output remains. */
int dc_outbox_pump(dc_outbox *o, const dc_link *link);

#endif
