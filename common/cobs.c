#include "common/cobs.h"

/* Starts a group: room for its code byte. */
static dc_cobs_status open_group(dc_cobs_encoder *e)
{
    if (e->len >= e->cap)
        return DC_COBS_E_SPACE;
    e->code_at = e->len++;
    e->code = 1;
    return DC_COBS_OK;
}

dc_cobs_status dc_cobs_begin(dc_cobs_encoder *e, uint8_t *dst, size_t cap)
{
    e->dst = dst;
    e->cap = cap;
    e->len = 0;
    return open_group(e);
}

dc_cobs_status dc_cobs_put(dc_cobs_encoder *e, const uint8_t *src, size_t len)
{
    for (size_t i = 0; i < len; i++) {
        /* A full group of 254 data bytes has no implied zero; the next one
         * starts only when data follows, so a block of exactly 254 costs one
         * byte. */
        if (e->code == 0 && open_group(e) != DC_COBS_OK)
            return DC_COBS_E_SPACE;
        if (src[i] == 0) {
            e->dst[e->code_at] = e->code;
            if (open_group(e) != DC_COBS_OK)
                return DC_COBS_E_SPACE;
            continue;
        }
        if (e->len >= e->cap)
            return DC_COBS_E_SPACE;
        e->dst[e->len++] = src[i];
        if (++e->code == 0xFF) {
            e->dst[e->code_at] = e->code;
            e->code = 0;
        }
    }
    return DC_COBS_OK;
}

size_t dc_cobs_end(dc_cobs_encoder *e)
{
    if (e->code != 0)
        e->dst[e->code_at] = e->code;
    return e->len;
}

dc_cobs_status dc_cobs_encode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap, size_t *written)
{
    if ((src == NULL && len > 0) || dst == NULL || written == NULL)
        return DC_COBS_E_ARG;
    dc_cobs_encoder e;
    dc_cobs_status s = dc_cobs_begin(&e, dst, cap);
    if (s == DC_COBS_OK)
        s = dc_cobs_put(&e, src, len);
    if (s == DC_COBS_OK)
        *written = dc_cobs_end(&e);
    return s;
}

dc_cobs_status dc_cobs_decode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap, size_t *written)
{
    if ((src == NULL && len > 0) || dst == NULL || written == NULL)
        return DC_COBS_E_ARG;
    size_t in = 0, out = 0;
    while (in < len) {
        uint8_t code = src[in++];
        if (code == 0)
            return DC_COBS_E_ZERO;
        size_t run = (size_t)code - 1;
        if (run > len - in)
            return DC_COBS_E_CUT;
        for (size_t k = 0; k < run; k++) {
            uint8_t b = src[in++];
            if (b == 0)
                return DC_COBS_E_ZERO;
            if (out >= cap)
                return DC_COBS_E_SPACE;
            dst[out++] = b;
        }
        if (code != 0xFF && in < len) {
            if (out >= cap)
                return DC_COBS_E_SPACE;
            dst[out++] = 0;
        }
    }
    *written = out;
    return DC_COBS_OK;
}
