/* Lets the fuzzer past a calibration record's length field and CRC, which
 * random bytes almost never get right, so it can reach the field checks. */
#ifndef DC_FUZZ_RECORD_H
#define DC_FUZZ_RECORD_H

#include <stddef.h>
#include <stdint.h>

#include "common/bytes.h"
#include "common/calib.h"
#include "common/crc32c.h"

/* Writes len into total_length and the CRC-32C of the rest into the last
 * four bytes, when the record is long enough to have both. */
static inline void fuzz_record_seal(uint8_t *rec, size_t len)
{
    if (len < DC_CALIB_FIXED_SIZE + 4 || len > UINT32_MAX)
        return;
    dc_put_u32le(rec + 8, (uint32_t)len);
    dc_put_u32le(rec + len - 4, dc_crc32c(rec, len - 4));
}

/* 1 when every section tag is one the encoder writes (pose, table), so the
 * record must re-encode to the very same bytes. Only for valid records. */
static inline int fuzz_record_known_sections(const uint8_t *rec, size_t len)
{
    size_t at = DC_CALIB_FIXED_SIZE, end = len - 4;
    while (at < end) {
        uint16_t tag = dc_get_u16le(rec + at);
        if (tag != DC_CALIB_SECTION_POSE && tag != DC_CALIB_SECTION_TABLE)
            return 0;
        at += DC_CALIB_SECTION_HEADER + dc_get_u32le(rec + at + 4);
    }
    return 1;
}

#endif
