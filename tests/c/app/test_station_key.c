/* The station key in the camera app over fake HAL parts: PROVISION_KEY,
 * signed and unsigned WRITE_CALIB, re-keying, a key store that fails, and
 * the key surviving a restart. Tags are computed here with common/hmac.c,
 * whose output is pinned to RFC 4231 by tests/c/common/test_hmac.c. */
#include "tests/c/test_util.h"

#include "common/calib.h"
#include "common/frame.h"
#include "common/hmac.h"
#include "common/wire.h"
#include "firmware/app/app.h"

#define CAM_W 64
#define CAM_H 48

#include "tests/c/app/fake_hal.h"
#include "tests/c/calib_fixture.h"

static void start_app(int with_key_store)
{
    fake_start_app("KEY-1", with_key_store);
}

static int setup(void **state)
{
    (void)state;
    memset(&F, 0, sizeof F);
    F.accept = F.budget = SIZE_MAX; /* a host that takes every byte at once */
    start_app(1);
    return 0;
}

/* Hands one message to the app and returns its single answer. */
static dc_msg exchange(const dc_msg *m)
{
    static uint8_t payload[4 + DC_CALIB_MAX_SIZE + 80];
    static uint8_t rx[DC_FRAME_DECODED_SIZE(4 + DC_CALIB_MAX_SIZE + 80)];
    size_t n = 0;
    assert_int_equal(dc_wire_encode(m, payload, sizeof payload, &n), DC_WIRE_OK);
    dc_frame f = {DC_PROTOCOL_VERSION, m->type, 42, payload, (uint32_t)n};
    F.out_len = 0;
    dc_app_handle_frame(&APP, &f);
    dc_app_step(&APP);
    dc_frame_decoder d;
    dc_frame_decoder_init(&d, rx, sizeof rx);
    dc_frame got_frame;
    int got = 0;
    size_t used = dc_frame_decoder_feed(&d, F.out, F.out_len, &got_frame, &got);
    assert_true(got);
    assert_true(used <= F.out_len);
    dc_msg a;
    memset(&a, 0, sizeof a);
    assert_int_equal(dc_wire_decode(got_frame.type, got_frame.payload, got_frame.payload_len, &a), DC_WIRE_OK);
    return a;
}

static void expect_nak(dc_msg a, uint16_t code, const char *text)
{
    assert_int_equal(a.type, DC_MSG_NAK);
    assert_int_equal(a.u.nak.code, code);
    assert_non_null(strstr(a.u.nak.text.text, text));
}

static const uint8_t KEY_A[32] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16,
                                  17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32};
static const uint8_t KEY_B[20] = {0xB0, 0xB1, 0xB2, 0xB3, 0xB4, 0xB5, 0xB6, 0xB7, 0xB8, 0xB9,
                                  0xBA, 0xBB, 0xBC, 0xBD, 0xBE, 0xBF, 0xC0, 0xC1, 0xC2, 0xC3};

static uint8_t REC[DC_CALIB_MAX_SIZE];

static size_t make_record(uint32_t sequence)
{
    dc_calib c = dc_test_calib(sequence, "KEY-1", CAM_W, CAM_H, 90, 90, 32, 24);
    size_t n = 0;
    assert_int_equal(dc_calib_encode(&c, REC, sizeof REC, &n), DC_CALIB_OK);
    return n;
}

static void sign(const uint8_t *key, size_t key_len, const char *label, const uint8_t *data, size_t len,
                 uint8_t tag[DC_HMAC_TAG])
{
    dc_hmac h;
    dc_hmac_init(&h, key, key_len);
    dc_hmac_update(&h, (const uint8_t *)label, strlen(label));
    dc_hmac_update(&h, data, len);
    dc_hmac_final(&h, tag);
}

static dc_msg write_msg(size_t n, const uint8_t *key, size_t key_len)
{
    dc_msg m;
    memset(&m, 0, sizeof m);
    m.type = DC_MSG_WRITE_CALIB;
    m.u.calib.record = REC;
    m.u.calib.record_len = (uint32_t)n;
    if (key != NULL) {
        sign(key, key_len, "DCAL-WRITE-CALIB-v1", REC, n, m.u.calib.auth_tag);
        m.u.calib.auth_tag_len = DC_HMAC_TAG;
    }
    return m;
}

static dc_msg provision_msg(const uint8_t *key, uint8_t key_len, const uint8_t *signer, size_t signer_len)
{
    dc_msg m;
    memset(&m, 0, sizeof m);
    m.type = DC_MSG_PROVISION_KEY;
    m.u.provision_key.key_len = key_len;
    memcpy(m.u.provision_key.key, key, key_len);
    if (signer != NULL) {
        uint8_t signed_part[1 + DC_WIRE_KEY_MAX];
        signed_part[0] = key_len;
        memcpy(signed_part + 1, key, key_len);
        sign(signer, signer_len, "DCAL-PROVISION-KEY-v1", signed_part, (size_t)1 + key_len,
             m.u.provision_key.auth_tag);
        m.u.provision_key.auth_tag_len = DC_HMAC_TAG;
    }
    return m;
}

static uint32_t info_capabilities(void)
{
    dc_msg h;
    memset(&h, 0, sizeof h);
    h.type = DC_MSG_HELLO;
    dc_msg a = exchange(&h);
    assert_int_equal(a.type, DC_MSG_INFO);
    return a.u.info.capabilities;
}

static void test_no_key_writes_as_before(void **state)
{
    (void)state;
    assert_false(info_capabilities() & DC_INFO_CAP_STATION_KEY);
    size_t n = make_record(1);
    dc_msg w = write_msg(n, NULL, 0);
    assert_int_equal(exchange(&w).type, DC_MSG_ACK);
    assert_int_equal(F.calib.len, n);
}

static void test_key_gates_writes(void **state)
{
    (void)state;
    dc_msg p = provision_msg(KEY_A, sizeof KEY_A, NULL, 0);
    dc_msg a = exchange(&p);
    assert_int_equal(a.type, DC_MSG_ACK);
    assert_int_equal(a.u.ack.value, sizeof KEY_A);
    assert_true(info_capabilities() & DC_INFO_CAP_STATION_KEY);

    size_t n = make_record(1);
    dc_msg w = write_msg(n, NULL, 0);
    expect_nak(exchange(&w), DC_NAK_AUTH_FAILED, "needs its tag");
    w = write_msg(n, KEY_B, sizeof KEY_B);
    expect_nak(exchange(&w), DC_NAK_AUTH_FAILED, "does not match");
    w = write_msg(n, KEY_A, sizeof KEY_A);
    w.u.calib.auth_tag[31] ^= 1; /* one bit off */
    expect_nak(exchange(&w), DC_NAK_AUTH_FAILED, "does not match");
    w = write_msg(n, KEY_A, sizeof KEY_A);
    w.u.calib.auth_tag_len = 31; /* a truncated tag */
    expect_nak(exchange(&w), DC_NAK_AUTH_FAILED, "does not match");
    assert_int_equal(F.calib.len, 0);
    assert_int_equal(F.calib.saves, 0);

    w = write_msg(n, KEY_A, sizeof KEY_A);
    a = exchange(&w);
    assert_int_equal(a.type, DC_MSG_ACK);
    assert_int_equal(a.u.ack.value, dc_calib_stored_crc(REC, n));
    assert_memory_equal(F.calib.data, REC, n);

    /* Write-protect comes before the key check, and names itself. */
    F.wp = 1;
    n = make_record(2);
    w = write_msg(n, KEY_A, sizeof KEY_A);
    expect_nak(exchange(&w), DC_NAK_WRITE_PROTECTED, "write-protect");
    F.wp = 0;
}

static void test_rekeying_needs_the_current_key(void **state)
{
    (void)state;
    dc_msg p = provision_msg(KEY_A, sizeof KEY_A, NULL, 0);
    assert_int_equal(exchange(&p).type, DC_MSG_ACK);
    size_t stored = F.key.len;
    uint8_t before[DC_CALIB_MAX_SIZE];
    memcpy(before, F.key.data, stored);

    p = provision_msg(KEY_B, sizeof KEY_B, NULL, 0);
    expect_nak(exchange(&p), DC_NAK_AUTH_FAILED, "already set");
    p = provision_msg(KEY_B, sizeof KEY_B, KEY_B, sizeof KEY_B); /* signed by itself */
    expect_nak(exchange(&p), DC_NAK_AUTH_FAILED, "already set");
    assert_int_equal(F.key.len, stored);
    assert_memory_equal(F.key.data, before, stored);

    p = provision_msg(KEY_B, sizeof KEY_B, KEY_A, sizeof KEY_A);
    assert_int_equal(exchange(&p).type, DC_MSG_ACK);
    size_t n = make_record(3);
    dc_msg w = write_msg(n, KEY_A, sizeof KEY_A);
    expect_nak(exchange(&w), DC_NAK_AUTH_FAILED, "does not match");
    w = write_msg(n, KEY_B, sizeof KEY_B);
    assert_int_equal(exchange(&w).type, DC_MSG_ACK);
}

static void test_key_survives_restart_and_store_failure(void **state)
{
    (void)state;
    dc_msg p = provision_msg(KEY_A, sizeof KEY_A, NULL, 0);
    assert_int_equal(exchange(&p).type, DC_MSG_ACK);
    start_app(1); /* a reboot: the key comes back from its store */
    assert_true(info_capabilities() & DC_INFO_CAP_STATION_KEY);
    size_t n = make_record(1);
    dc_msg w = write_msg(n, NULL, 0);
    expect_nak(exchange(&w), DC_NAK_AUTH_FAILED, "needs its tag");

    /* A failed key save keeps the old key in force. */
    F.key.fail_saves = 1;
    p = provision_msg(KEY_B, sizeof KEY_B, KEY_A, sizeof KEY_A);
    expect_nak(exchange(&p), DC_NAK_STORE_FAILED, "key store");
    w = write_msg(n, KEY_A, sizeof KEY_A);
    assert_int_equal(exchange(&w).type, DC_MSG_ACK);

    /* A corrupt key blob is no key (never a half key). */
    F.key.data[4] = 3; /* length below the minimum */
    start_app(1);
    assert_false(info_capabilities() & DC_INFO_CAP_STATION_KEY);
}

static void test_no_key_store_no_key(void **state)
{
    (void)state;
    start_app(0);
    dc_msg p = provision_msg(KEY_A, sizeof KEY_A, NULL, 0);
    expect_nak(exchange(&p), DC_NAK_BAD_STATE, "no key store");
    F.wp = 1;
    start_app(1);
    expect_nak(exchange(&p), DC_NAK_WRITE_PROTECTED, "write-protect");
    assert_int_equal(F.key.saves, 0);
}

DC_TEST_MAIN(
    cmocka_unit_test_setup_teardown(test_no_key_writes_as_before, setup, teardown),
    cmocka_unit_test_setup_teardown(test_key_gates_writes, setup, teardown),
    cmocka_unit_test_setup_teardown(test_rekeying_needs_the_current_key, setup, teardown),
    cmocka_unit_test_setup_teardown(test_key_survives_restart_and_store_failure, setup, teardown),
    cmocka_unit_test_setup_teardown(test_no_key_store_no_key, setup, teardown))
