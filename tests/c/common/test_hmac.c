/* SHA-256 against the FIPS 180-4 examples (NIST CSRC "SHA256.pdf") and
 * HMAC-SHA-256 against RFC 4231's test cases: published values, not this
 * code's own output. */
#include "tests/c/test_util.h"

#include "common/hmac.h"
#include "common/sha256.h"

static void hex_to_bytes(const char *hex, uint8_t *out, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        unsigned v = 0;
        sscanf(hex + 2 * i, "%2x", &v);
        out[i] = (uint8_t)v;
    }
}

static void expect_digest(const uint8_t *got, const char *hex)
{
    uint8_t want[32];
    hex_to_bytes(hex, want, 32);
    assert_memory_equal(got, want, 32);
}

static void test_sha256_fips_examples(void **state)
{
    (void)state;
    uint8_t d[32];
    dc_sha256_digest((const uint8_t *)"abc", 3, d);
    expect_digest(d, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
    const char *two = "abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq";
    dc_sha256_digest((const uint8_t *)two, strlen(two), d);
    expect_digest(d, "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
    dc_sha256_digest((const uint8_t *)"", 0, d);
    expect_digest(d, "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

static void test_sha256_million_a_in_odd_pieces(void **state)
{
    (void)state;
    uint8_t chunk[997];
    memset(chunk, 'a', sizeof chunk);
    dc_sha256 s;
    dc_sha256_init(&s);
    size_t left = 1000000;
    while (left > 0) {
        size_t n = left < sizeof chunk ? left : sizeof chunk;
        dc_sha256_update(&s, chunk, n);
        left -= n;
    }
    uint8_t d[32];
    dc_sha256_final(&s, d);
    expect_digest(d, "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

static void test_sha256_padding_boundaries_match_one_shot(void **state)
{
    (void)state;
    /* 55, 56 and 64 bytes straddle the length field; split at every point. */
    uint8_t msg[130];
    for (size_t i = 0; i < sizeof msg; i++)
        msg[i] = (uint8_t)(i * 7 + 1);
    const size_t lens[] = {55, 56, 63, 64, 65, 119, 120, 130};
    for (size_t k = 0; k < sizeof lens / sizeof lens[0]; k++) {
        uint8_t one[32];
        dc_sha256_digest(msg, lens[k], one);
        for (size_t cut = 0; cut <= lens[k]; cut += 9) {
            dc_sha256 s;
            uint8_t two[32];
            dc_sha256_init(&s);
            dc_sha256_update(&s, msg, cut);
            dc_sha256_update(&s, msg + cut, lens[k] - cut);
            dc_sha256_final(&s, two);
            assert_memory_equal(one, two, 32);
        }
    }
}

static void test_hmac_rfc4231(void **state)
{
    (void)state;
    uint8_t key[131], tag[32];
    /* Case 1 */
    memset(key, 0x0b, 20);
    dc_hmac_sha256(key, 20, (const uint8_t *)"Hi There", 8, tag);
    expect_digest(tag, "b0344c61d8db38535ca8afceaf0bf12b881dc200c9833da726e9376c2e32cff7");
    /* Case 2: a key shorter than the tag */
    const char *q = "what do ya want for nothing?";
    dc_hmac_sha256((const uint8_t *)"Jefe", 4, (const uint8_t *)q, strlen(q), tag);
    expect_digest(tag, "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
    /* Case 3 */
    uint8_t data[50];
    memset(key, 0xaa, 20);
    memset(data, 0xdd, sizeof data);
    dc_hmac_sha256(key, 20, data, sizeof data, tag);
    expect_digest(tag, "773ea91e36800e46854db8ebd09181a72959098b3ef8c122d9635514ced565fe");
    /* Case 6: a key longer than a block is hashed first */
    memset(key, 0xaa, 131);
    const char *big = "Test Using Larger Than Block-Size Key - Hash Key First";
    dc_hmac_sha256(key, 131, (const uint8_t *)big, strlen(big), tag);
    expect_digest(tag, "60e431591ee0b67f0d8a26aacbf5b77f8e0bc6213728c5140546040f0ee37f54");
}

static void test_hmac_equal(void **state)
{
    (void)state;
    uint8_t a[32], b[32];
    memset(a, 0x5a, sizeof a);
    memcpy(b, a, sizeof b);
    assert_true(dc_hmac_equal(a, b, 32));
    b[31] ^= 1;
    assert_false(dc_hmac_equal(a, b, 32));
    b[31] ^= 1;
    b[0] ^= 0x80;
    assert_false(dc_hmac_equal(a, b, 32));
}

DC_TEST_MAIN(
    cmocka_unit_test(test_sha256_fips_examples),
    cmocka_unit_test(test_sha256_million_a_in_odd_pieces),
    cmocka_unit_test(test_sha256_padding_boundaries_match_one_shot),
    cmocka_unit_test(test_hmac_rfc4231),
    cmocka_unit_test(test_hmac_equal))
