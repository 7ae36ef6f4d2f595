#include "common/frame.h"

#include "common/bytes.h"
#include "common/cobs.h"
#include "common/crc32c.h"

dc_frame_status dc_frame_encode(uint8_t type, uint16_t seq, const uint8_t *payload, size_t payload_len,
                                uint8_t *out, size_t cap, size_t *written)
{
    if ((payload == NULL && payload_len > 0) || out == NULL || written == NULL)
        return DC_FRAME_E_ARG;
    if (payload_len > DC_FRAME_MAX_PAYLOAD)
        return DC_FRAME_E_TOO_BIG;
    if (cap < 2)
        return DC_FRAME_E_SPACE;
    /* COBS runs over header || payload || crc without copying them into one
     * block: the three pieces are encoded as one stream. */
    uint8_t head[DC_FRAME_HEADER_SIZE];
    head[0] = DC_PROTOCOL_VERSION;
    head[1] = type;
    dc_put_u16le(head + 2, seq);
    dc_put_u32le(head + 4, (uint32_t)payload_len);
    uint32_t crc = dc_crc32c_update(DC_CRC32C_INIT, head, sizeof head);
    crc = dc_crc32c_final(dc_crc32c_update(crc, payload, payload_len));
    uint8_t tail[DC_FRAME_CRC_SIZE];
    dc_put_u32le(tail, crc);

    out[0] = 0x00;
    dc_cobs_encoder e;
    if (dc_cobs_begin(&e, out + 1, cap - 1) != DC_COBS_OK || dc_cobs_put(&e, head, sizeof head) != DC_COBS_OK ||
        dc_cobs_put(&e, payload, payload_len) != DC_COBS_OK || dc_cobs_put(&e, tail, sizeof tail) != DC_COBS_OK)
        return DC_FRAME_E_SPACE;
    size_t at = 1 + dc_cobs_end(&e);
    if (at >= cap)
        return DC_FRAME_E_SPACE;
    out[at++] = 0x00;
    *written = at;
    return DC_FRAME_OK;
}

void dc_frame_decoder_init(dc_frame_decoder *d, uint8_t *buf, size_t cap)
{
    d->buf = buf;
    d->cap = buf == NULL ? 0 : cap;
    d->len = 0;
    d->group_left = 0;
    d->group_code = 0;
    d->discarding = 0;
    dc_frame_stats zero = {0, 0, 0, 0, 0, 0, 0};
    d->stats = zero;
}

static void restart(dc_frame_decoder *d)
{
    d->len = 0;
    d->group_left = 0;
    d->group_code = 0;
    d->discarding = 0;
}

static void store(dc_frame_decoder *d, uint8_t b)
{
    if (d->len >= d->cap) {
        d->stats.oversize++;
        d->discarding = 1;
        return;
    }
    d->buf[d->len++] = b;
}

/* Called at a delimiter with the decoded bytes; returns 1 for a valid frame. */
static int finish(dc_frame_decoder *d, dc_frame *frame)
{
    if (d->discarding)
        return 0; /* already counted as oversize */
    if (d->group_code == 0)
        return 0; /* empty: idle fill or the leading delimiter */
    if (d->group_left != 0) {
        d->stats.cobs_errors++;
        return 0;
    }
    if (d->len < DC_FRAME_OVERHEAD) {
        d->stats.too_short++;
        return 0;
    }
    size_t body = d->len - DC_FRAME_CRC_SIZE;
    if (dc_crc32c(d->buf, body) != dc_get_u32le(d->buf + body)) {
        d->stats.crc_errors++;
        return 0;
    }
    if (d->buf[0] != DC_PROTOCOL_VERSION) {
        d->stats.bad_version++;
        return 0;
    }
    uint32_t declared = dc_get_u32le(d->buf + 4);
    if (declared > DC_FRAME_MAX_PAYLOAD || declared != body - DC_FRAME_HEADER_SIZE) {
        d->stats.bad_length++;
        return 0;
    }
    frame->version = d->buf[0];
    frame->type = d->buf[1];
    frame->seq = dc_get_u16le(d->buf + 2);
    frame->payload = d->buf + DC_FRAME_HEADER_SIZE;
    frame->payload_len = declared;
    d->stats.frames++;
    return 1;
}

size_t dc_frame_decoder_feed(dc_frame_decoder *d, const uint8_t *data, size_t len, dc_frame *frame, int *got)
{
    if (got != NULL)
        *got = 0;
    if (d == NULL || frame == NULL || got == NULL || (data == NULL && len > 0))
        return 0;
    for (size_t i = 0; i < len; i++) {
        uint8_t b = data[i];
        if (b == 0x00) {
            int ok = finish(d, frame);
            restart(d);
            if (ok) {
                *got = 1;
                return i + 1;
            }
            continue;
        }
        if (d->discarding)
            continue;
        if (d->group_left > 0) {
            store(d, b);
            d->group_left--;
            continue;
        }
        /* b is a code byte; the group before it ends in an implied zero
         * unless it was a full 254-byte group or this is the first. */
        if (d->group_code != 0 && d->group_code != 0xFF)
            store(d, 0x00);
        d->group_code = b;
        d->group_left = (uint8_t)(b - 1);
    }
    return len;
}
