#include "common/cobs.h"

dc_cobs_status dc_cobs_encode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap, size_t *written)
{
    if ((src == NULL && len > 0) || dst == NULL || written == NULL)
        return DC_COBS_E_ARG;
    size_t out = 0;
    size_t code_at = 0; /* where the current group's code byte goes */
    uint8_t code = 1;
    if (cap == 0)
        return DC_COBS_E_SPACE;
    out = 1;
    for (size_t i = 0; i < len; i++) {
        if (src[i] == 0) {
            dst[code_at] = code;
            if (out >= cap)
                return DC_COBS_E_SPACE;
            code_at = out++;
            code = 1;
            continue;
        }
        if (out >= cap)
            return DC_COBS_E_SPACE;
        dst[out++] = src[i];
        code++;
        /* A full group of 254 data bytes has no implied zero; start another
         * only if data remains, so a block of exactly 254 costs one byte. */
        if (code == 0xFF && i + 1 < len) {
            dst[code_at] = code;
            if (out >= cap)
                return DC_COBS_E_SPACE;
            code_at = out++;
            code = 1;
        }
    }
    dst[code_at] = code;
    *written = out;
    return DC_COBS_OK;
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
