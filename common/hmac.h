/* HMAC-SHA-256 (RFC 2104 with FIPS 180-4 SHA-256), for the station key
 * that authorises WRITE_CALIB (common/PROTOCOL.md, "Station key"). */
#ifndef DC_COMMON_HMAC_H
#define DC_COMMON_HMAC_H

#include <stddef.h>
#include <stdint.h>

#include "common/sha256.h"

#define DC_HMAC_TAG 32

typedef struct {
    dc_sha256 inner;
    uint8_t opad_key[DC_SHA256_BLOCK];
} dc_hmac;

/* A key longer than one block is hashed first, as RFC 2104 says. */
void dc_hmac_init(dc_hmac *h, const uint8_t *key, size_t key_len);
void dc_hmac_update(dc_hmac *h, const uint8_t *data, size_t len);
void dc_hmac_final(dc_hmac *h, uint8_t tag[DC_HMAC_TAG]);

void dc_hmac_sha256(const uint8_t *key, size_t key_len, const uint8_t *data, size_t len, uint8_t tag[DC_HMAC_TAG]);

/* 1 when the first n bytes of a and b are equal; the time taken does not
 * depend on where they differ, so a tag cannot be guessed byte by byte. */
int dc_hmac_equal(const uint8_t *a, const uint8_t *b, size_t n);

#endif
