/* COBS against the worked examples of the COBS paper / Wikipedia, plus
 * round trips and malformed input. */
#include "tests/c/test_util.h"

#include "common/cobs.h"

static void check_pair(const uint8_t *raw, size_t raw_len, const uint8_t *enc, size_t enc_len)
{
    uint8_t out[600];
    size_t n = 0;
    assert_int_equal(dc_cobs_encode(raw, raw_len, out, sizeof out, &n), DC_COBS_OK);
    assert_int_equal(n, enc_len);
    assert_memory_equal(out, enc, enc_len);
    assert_int_equal(dc_cobs_decode(enc, enc_len, out, sizeof out, &n), DC_COBS_OK);
    assert_int_equal(n, raw_len);
    if (raw_len > 0)
        assert_memory_equal(out, raw, raw_len);
}

static void test_published_examples(void **state)
{
    (void)state;
    check_pair((const uint8_t[]){0x00}, 1, (const uint8_t[]){0x01, 0x01}, 2);
    check_pair((const uint8_t[]){0x00, 0x00}, 2, (const uint8_t[]){0x01, 0x01, 0x01}, 3);
    check_pair((const uint8_t[]){0x00, 0x11, 0x00}, 3, (const uint8_t[]){0x01, 0x02, 0x11, 0x01}, 4);
    check_pair((const uint8_t[]){0x11, 0x22, 0x00, 0x33}, 4, (const uint8_t[]){0x03, 0x11, 0x22, 0x02, 0x33}, 5);
    check_pair((const uint8_t[]){0x11, 0x22, 0x33, 0x44}, 4, (const uint8_t[]){0x05, 0x11, 0x22, 0x33, 0x44}, 5);
    check_pair((const uint8_t[]){0x11, 0x00, 0x00, 0x00}, 4, (const uint8_t[]){0x02, 0x11, 0x01, 0x01, 0x01}, 5);
    check_pair(NULL, 0, (const uint8_t[]){0x01}, 1);
}

static void test_long_runs(void **state)
{
    (void)state;
    uint8_t raw[255], enc[260];
    /* 01..FE (254 bytes) -> FF 01..FE: one full group, no extra code byte. */
    for (int i = 0; i < 254; i++)
        raw[i] = (uint8_t)(i + 1);
    enc[0] = 0xFF;
    memcpy(enc + 1, raw, 254);
    check_pair(raw, 254, enc, 255);
    /* 00 01..FE (255 bytes) -> 01 FF 01..FE */
    raw[0] = 0;
    for (int i = 1; i < 255; i++)
        raw[i] = (uint8_t)i;
    enc[0] = 0x01;
    enc[1] = 0xFF;
    memcpy(enc + 2, raw + 1, 254);
    check_pair(raw, 255, enc, 256);
    /* 01..FF (255 bytes) -> FF 01..FE 02 FF */
    for (int i = 0; i < 255; i++)
        raw[i] = (uint8_t)(i + 1);
    enc[0] = 0xFF;
    memcpy(enc + 1, raw, 254);
    enc[255] = 0x02;
    enc[256] = 0xFF;
    check_pair(raw, 255, enc, 257);
}

static void test_round_trip_has_no_zero_and_respects_bound(void **state)
{
    (void)state;
    static uint8_t raw[2000], enc[DC_COBS_MAX_ENCODED(2000)], back[2000];
    uint32_t x = 12345;
    for (size_t len = 0; len < sizeof raw; len += 97) {
        for (size_t i = 0; i < len; i++) {
            x = x * 1103515245u + 12345u;
            raw[i] = (x >> 24) % 3 == 0 ? 0 : (uint8_t)(x >> 16);
        }
        size_t n = 0, m = 0;
        assert_int_equal(dc_cobs_encode(raw, len, enc, sizeof enc, &n), DC_COBS_OK);
        assert_true(n <= DC_COBS_MAX_ENCODED(len));
        assert_null(memchr(enc, 0, n));
        assert_int_equal(dc_cobs_decode(enc, n, back, sizeof back, &m), DC_COBS_OK);
        assert_int_equal(m, len);
        assert_memory_equal(back, raw, len);
    }
}

/* Encodes raw cut into three pieces at a <= b with the streaming encoder. */
static dc_cobs_status encode_in_pieces(const uint8_t *raw, size_t len, size_t a, size_t b, uint8_t *out, size_t cap,
                                       size_t *n)
{
    dc_cobs_encoder e;
    dc_cobs_status s = dc_cobs_begin(&e, out, cap);
    if (s == DC_COBS_OK)
        s = dc_cobs_put(&e, raw, a);
    if (s == DC_COBS_OK)
        s = dc_cobs_put(&e, raw + a, b - a);
    if (s == DC_COBS_OK)
        s = dc_cobs_put(&e, raw + b, len - b);
    if (s == DC_COBS_OK)
        *n = dc_cobs_end(&e);
    return s;
}

static void test_pieces_encode_as_the_joined_block(void **state)
{
    (void)state;
    /* Runs of non-zero bytes across the 254-byte group limit, zeros at and
     * around the cuts, and a block that ends on a full group. */
    static uint8_t raw[700], whole[DC_COBS_MAX_ENCODED(700)], pieces[DC_COBS_MAX_ENCODED(700)];
    for (size_t i = 0; i < sizeof raw; i++)
        raw[i] = (i % 300 == 299 || i == 508) ? 0 : (uint8_t)(i % 255 + 1);
    const size_t lens[] = {0, 1, 254, 255, 508, 509, 700};
    for (size_t l = 0; l < sizeof lens / sizeof lens[0]; l++) {
        size_t len = lens[l], n = 0;
        assert_int_equal(dc_cobs_encode(raw, len, whole, sizeof whole, &n), DC_COBS_OK);
        for (size_t a = 0; a <= len; a += (len > 20 ? 127 : 1))
            for (size_t b = a; b <= len; b += (len > 20 ? 61 : 1)) {
                size_t m = 0;
                assert_int_equal(encode_in_pieces(raw, len, a, b, pieces, sizeof pieces, &m), DC_COBS_OK);
                assert_int_equal(m, n);
                assert_memory_equal(pieces, whole, n);
            }
        /* room for exactly the encoding and no less */
        for (size_t cap = 0; cap <= n; cap++) {
            size_t m = 0;
            dc_cobs_status want = cap < n ? DC_COBS_E_SPACE : DC_COBS_OK;
            assert_int_equal(encode_in_pieces(raw, len, len / 3, len / 2, pieces, cap, &m), want);
            assert_int_equal(dc_cobs_encode(raw, len, pieces, cap, &m), want);
        }
    }
}

static void test_rejects_malformed_and_small_buffers(void **state)
{
    (void)state;
    uint8_t out[16];
    size_t n;
    assert_int_equal(dc_cobs_decode((const uint8_t[]){0x05, 0x11, 0x22}, 3, out, sizeof out, &n), DC_COBS_E_CUT);
    assert_int_equal(dc_cobs_decode((const uint8_t[]){0x03, 0x00, 0x22}, 3, out, sizeof out, &n), DC_COBS_E_ZERO);
    assert_int_equal(dc_cobs_decode((const uint8_t[]){0x00}, 1, out, sizeof out, &n), DC_COBS_E_ZERO);
    assert_int_equal(dc_cobs_decode((const uint8_t[]){0x03, 0x11, 0x22, 0x02, 0x33}, 5, out, 3, &n),
                     DC_COBS_E_SPACE);
    assert_int_equal(dc_cobs_encode((const uint8_t[]){1, 2, 3, 4}, 4, out, 4, &n), DC_COBS_E_SPACE);
    assert_int_equal(dc_cobs_encode(NULL, 4, out, sizeof out, &n), DC_COBS_E_ARG);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_published_examples),
    cmocka_unit_test(test_long_runs),
    cmocka_unit_test(test_round_trip_has_no_zero_and_respects_bound),
    cmocka_unit_test(test_pieces_encode_as_the_joined_block),
    cmocka_unit_test(test_rejects_malformed_and_small_buffers))
