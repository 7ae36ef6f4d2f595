/* HMAC after RFC 2104: H((K ^ opad) || H((K ^ ipad) || text)). */
#include "common/hmac.h"

#include <string.h>

void dc_hmac_init(dc_hmac *h, const uint8_t *key, size_t key_len)
{
    uint8_t k[DC_SHA256_BLOCK];
    memset(k, 0, sizeof k);
    if (key_len > DC_SHA256_BLOCK)
        dc_sha256_digest(key, key_len, k);
    else if (key_len > 0)
        memcpy(k, key, key_len);
    uint8_t ipad[DC_SHA256_BLOCK];
    for (int i = 0; i < DC_SHA256_BLOCK; i++) {
        ipad[i] = (uint8_t)(k[i] ^ 0x36u);
        h->opad_key[i] = (uint8_t)(k[i] ^ 0x5cu);
    }
    dc_sha256_init(&h->inner);
    dc_sha256_update(&h->inner, ipad, sizeof ipad);
    memset(k, 0, sizeof k);
    memset(ipad, 0, sizeof ipad);
}

void dc_hmac_update(dc_hmac *h, const uint8_t *data, size_t len) { dc_sha256_update(&h->inner, data, len); }

void dc_hmac_final(dc_hmac *h, uint8_t tag[DC_HMAC_TAG])
{
    uint8_t inner[DC_SHA256_DIGEST];
    dc_sha256_final(&h->inner, inner);
    dc_sha256 outer;
    dc_sha256_init(&outer);
    dc_sha256_update(&outer, h->opad_key, sizeof h->opad_key);
    dc_sha256_update(&outer, inner, sizeof inner);
    dc_sha256_final(&outer, tag);
    memset(h, 0, sizeof *h);
}

void dc_hmac_sha256(const uint8_t *key, size_t key_len, const uint8_t *data, size_t len, uint8_t tag[DC_HMAC_TAG])
{
    dc_hmac h;
    dc_hmac_init(&h, key, key_len);
    dc_hmac_update(&h, data, len);
    dc_hmac_final(&h, tag);
}

int dc_hmac_equal(const uint8_t *a, const uint8_t *b, size_t n)
{
    uint8_t diff = 0;
    for (size_t i = 0; i < n; i++)
        diff |= (uint8_t)(a[i] ^ b[i]);
    return diff == 0;
}
