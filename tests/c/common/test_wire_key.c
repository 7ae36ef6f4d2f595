/* PROVISION_KEY's decoder: every length checked before a byte is copied
 * (PROTOCOL.md 3.6); the golden bytes themselves are in test_vectors.c. */
#include "tests/c/test_util.h"

#include "common/wire.h"

static size_t build(uint8_t *p, unsigned key_len, unsigned tag_len, size_t key_bytes, size_t tag_bytes)
{
    size_t n = 0;
    p[n++] = (uint8_t)key_len;
    for (size_t i = 0; i < key_bytes; i++)
        p[n++] = (uint8_t)(0x40 + i);
    p[n++] = (uint8_t)tag_len;
    for (size_t i = 0; i < tag_bytes; i++)
        p[n++] = (uint8_t)(0x80 + i);
    return n;
}

static void test_good_payload_decodes_and_reencodes(void **state)
{
    (void)state;
    uint8_t p[200], again[200];
    size_t n = build(p, 32, 32, 32, 32);
    dc_msg m;
    assert_int_equal(dc_wire_decode(DC_MSG_PROVISION_KEY, p, n, &m), DC_WIRE_OK);
    assert_int_equal(m.u.provision_key.key_len, 32);
    assert_int_equal(m.u.provision_key.key[31], 0x40 + 31);
    assert_int_equal(m.u.provision_key.auth_tag_len, 32);
    size_t w = 0;
    assert_int_equal(dc_wire_encode(&m, again, sizeof again, &w), DC_WIRE_OK);
    assert_int_equal(w, n);
    assert_memory_equal(again, p, n);
    n = build(p, 16, 0, 16, 0); /* the shortest key, no tag */
    assert_int_equal(dc_wire_decode(DC_MSG_PROVISION_KEY, p, n, &m), DC_WIRE_OK);
    assert_int_equal(n, 18);
    assert_int_equal(dc_wire_max_payload(DC_MSG_PROVISION_KEY), 130);
}

static void test_bad_lengths_are_refused(void **state)
{
    (void)state;
    uint8_t p[400];
    memset(p, 0, sizeof p);
    dc_msg m;
    assert_int_equal(dc_wire_decode(DC_MSG_PROVISION_KEY, p, 0, &m), DC_WIRE_E_SHORT);
    size_t n = build(p, 15, 0, 15, 0);
    assert_int_equal(dc_wire_decode(DC_MSG_PROVISION_KEY, p, n, &m), DC_WIRE_E_RANGE);
    n = build(p, 65, 0, 65, 0);
    assert_int_equal(dc_wire_decode(DC_MSG_PROVISION_KEY, p, n, &m), DC_WIRE_E_RANGE);
    n = build(p, 200, 0, 200, 0); /* a length far past the key array */
    assert_int_equal(dc_wire_decode(DC_MSG_PROVISION_KEY, p, n, &m), DC_WIRE_E_RANGE);
    n = build(p, 32, 65, 32, 65);
    assert_int_equal(dc_wire_decode(DC_MSG_PROVISION_KEY, p, n, &m), DC_WIRE_E_RANGE);
    n = build(p, 32, 0, 20, 0); /* the key stops early */
    assert_int_equal(dc_wire_decode(DC_MSG_PROVISION_KEY, p, n - 1, &m), DC_WIRE_E_SHORT);
    n = build(p, 32, 32, 32, 10); /* the tag stops early */
    assert_int_equal(dc_wire_decode(DC_MSG_PROVISION_KEY, p, n, &m), DC_WIRE_E_SHORT);
    n = build(p, 32, 0, 32, 0);
    p[n++] = 0;
    assert_int_equal(dc_wire_decode(DC_MSG_PROVISION_KEY, p, n, &m), DC_WIRE_E_TRAILING);
}

static void test_encoder_refuses_what_the_decoder_would(void **state)
{
    (void)state;
    uint8_t out[200];
    size_t w = 0;
    dc_msg m;
    memset(&m, 0, sizeof m);
    m.type = DC_MSG_PROVISION_KEY;
    m.u.provision_key.key_len = 8;
    assert_int_equal(dc_wire_encode(&m, out, sizeof out, &w), DC_WIRE_E_RANGE);
    m.u.provision_key.key_len = 32;
    m.u.provision_key.auth_tag_len = 65;
    assert_int_equal(dc_wire_encode(&m, out, sizeof out, &w), DC_WIRE_E_RANGE);
    m.u.provision_key.auth_tag_len = 0;
    assert_int_equal(dc_wire_encode(&m, out, 10, &w), DC_WIRE_E_SPACE);
    assert_string_equal(dc_wire_type_name(DC_MSG_PROVISION_KEY), "PROVISION_KEY");
    assert_string_equal(dc_nak_code_name(DC_NAK_WRITE_PROTECTED), "WRITE_PROTECTED");
}

DC_TEST_MAIN(
    cmocka_unit_test(test_good_payload_decodes_and_reencodes),
    cmocka_unit_test(test_bad_lengths_are_refused),
    cmocka_unit_test(test_encoder_refuses_what_the_decoder_would))
