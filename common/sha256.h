/* SHA-256 (FIPS 180-4), streaming, no allocation. Used for the station
 * key's HMAC (common/hmac.h); checked against the FIPS test vectors. */
#ifndef DC_COMMON_SHA256_H
#define DC_COMMON_SHA256_H

#include <stddef.h>
#include <stdint.h>

#define DC_SHA256_BLOCK 64
#define DC_SHA256_DIGEST 32

typedef struct {
    uint32_t h[8];
    uint64_t total_bytes;
    uint8_t block[DC_SHA256_BLOCK];
    size_t block_len;
} dc_sha256;

void dc_sha256_init(dc_sha256 *s);
void dc_sha256_update(dc_sha256 *s, const uint8_t *data, size_t len);
void dc_sha256_final(dc_sha256 *s, uint8_t out[DC_SHA256_DIGEST]);

/* One-shot digest of data. */
void dc_sha256_digest(const uint8_t *data, size_t len, uint8_t out[DC_SHA256_DIGEST]);

#endif
