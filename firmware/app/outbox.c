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

int dc_outbox_pump(dc_outbox *o, const dc_link *link)
{
    for (;;) {
        if (o->inflight >= 0) {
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
        } else {
            return 0;
        }
    }
}
