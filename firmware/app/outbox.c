#include "firmware/app/outbox.h"

#include <string.h>

void dc_outbox_init(dc_outbox *o, uint8_t *reply, size_t reply_cap, uint8_t *dots0, uint8_t *dots1, size_t dots_cap)
{
    memset(o, 0, sizeof *o);
    o->reply = reply;
    o->reply_cap = reply_cap;
    o->dots[0] = dots0;
    o->dots[1] = dots1;
    o->dots_cap = dots_cap;
    o->inflight = -1;
    o->pending = -1;
}

void dc_outbox_set_chunk_buffer(dc_outbox *o, uint8_t *chunk, size_t chunk_cap)
{
    o->chunk = chunk;
    o->chunk_cap = chunk == NULL ? 0 : chunk_cap;
    o->chunk_len = o->chunk_sent = 0;
}

uint8_t *dc_outbox_chunk_space(dc_outbox *o) { return o->chunk == NULL || o->chunk_len > 0 ? NULL : o->chunk; }

void dc_outbox_chunk_commit(dc_outbox *o, size_t n)
{
    o->chunk_len = n;
    o->chunk_sent = 0;
}

int dc_outbox_chunk_cancel(dc_outbox *o)
{
    if (o->chunk_len == 0 || o->chunk_sent > 0)
        return 0;
    o->chunk_len = 0;
    return 1;
}

uint8_t *dc_outbox_reply_space(dc_outbox *o, size_t n)
{
    if (o->reply_cap - o->reply_len < n && o->reply_sent > 0) {
        memmove(o->reply, o->reply + o->reply_sent, o->reply_len - o->reply_sent);
        o->reply_len -= o->reply_sent;
        o->reply_sent = 0;
    }
    if (o->reply_cap - o->reply_len < n) {
        o->replies_dropped++;
        return NULL;
    }
    return o->reply + o->reply_len;
}

void dc_outbox_reply_commit(dc_outbox *o, size_t n) { o->reply_len += n; }

/* The buffer that is not on the wire. */
static int free_dots_buffer(const dc_outbox *o) { return o->inflight == 0 ? 1 : 0; }

uint8_t *dc_outbox_dots_space(dc_outbox *o) { return o->dots[free_dots_buffer(o)]; }

void dc_outbox_dots_commit(dc_outbox *o, size_t n)
{
    int k = free_dots_buffer(o);
    if (o->pending >= 0)
        o->dots_dropped++; /* the host has not taken the previous one yet */
    o->dots_len[k] = n;
    o->pending = k;
}

/* Writes buf[*sent..len); returns 1 when it is all out, 0 when the link is
 * full, -1 on a link error. */
static int write_some(const dc_link *link, const uint8_t *buf, size_t len, size_t *sent)
{
    while (*sent < len) {
        size_t chunk = len - *sent;
        if (chunk > 65536)
            chunk = 65536;
        int32_t w = link->write(link->ctx, buf + *sent, chunk);
        if (w < 0)
            return -1;
        if (w == 0)
            return 0;
        *sent += (size_t)w;
    }
    return 1;
}

/* The queued chunk: 1 when it is all out, 0 when the link is full, and on a
 * link error it is thrown away like a DOTS (the next frame resynchronises). */
static int pump_chunk(dc_outbox *o, const dc_link *link)
{
    int r = write_some(link, o->chunk, o->chunk_len, &o->chunk_sent);
    if (r < 0) {
        o->write_errors++;
        o->chunk_len = o->chunk_sent = 0;
        return -1;
    }
    if (r == 1)
        o->chunk_len = o->chunk_sent = 0;
    return r;
}

int dc_outbox_pump(dc_outbox *o, const dc_link *link)
{
    for (;;) {
        if (o->chunk_sent > 0) {
            /* A chunk partly on the wire is finished first: frames stay whole. */
            int r = pump_chunk(o, link);
            if (r < 0)
                return 0;
            if (r == 0)
                return 1;
        } else if (o->inflight >= 0) {
            int r = write_some(link, o->dots[o->inflight], o->dots_len[o->inflight], &o->dots_sent);
            if (r < 0) {
                /* The host went away mid-frame; its rest is worthless and the
                 * next frame's leading delimiter resynchronises a new host. */
                o->write_errors++;
                o->dots_dropped++;
                o->inflight = -1;
                return 0;
            }
            if (r == 0)
                return 1;
            o->inflight = -1;
        } else if (o->reply_sent < o->reply_len) {
            int r = write_some(link, o->reply, o->reply_len, &o->reply_sent);
            if (r < 0) {
                o->write_errors++;
                o->reply_len = o->reply_sent = 0;
                return 0;
            }
            if (r == 0)
                return 1;
            o->reply_len = o->reply_sent = 0;
        } else if (o->pending >= 0) {
            o->inflight = o->pending;
            o->pending = -1;
            o->dots_sent = 0;
        } else if (o->chunk_len > 0) {
            int r = pump_chunk(o, link);
            if (r < 0)
                return 0;
            if (r == 0)
                return 1;
        } else {
            return 0;
        }
    }
}
