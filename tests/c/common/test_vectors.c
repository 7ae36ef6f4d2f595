/* Golden byte vectors: tests/vectors/ freezes the wire format. Each file
 * must equal what the encoder makes of the message described in golden.h,
 * and must decode back to a message that re-encodes to the same bytes. A
 * second test shows that changing any single byte of any vector is caught.
 *
 * This program only reads the vectors, whatever the environment holds; they
 * are written by tests/c/common/gen_vectors.c through `make vectors`, for a
 * deliberate, versioned format change (see tests/vectors/README.md). */
#include "tests/c/test_util.h"

#include "tests/c/common/golden.h"

#define MAX_VECTOR GOLDEN_MAX_VECTOR

static golden_case cases[GOLDEN_COUNT];

static int setup(void **state)
{
    (void)state;
    golden_build_record();
    if (golden_record_len == 0)
        return -1;
    golden_messages(cases);
    return 0;
}

/* 1 when bytes are exactly the golden frame and decode back to it. */
static int vector_matches(const golden_case *g, const uint8_t *bytes, size_t len)
{
    static uint8_t want[MAX_VECTOR], again[MAX_VECTOR], rx[MAX_VECTOR];
    size_t n = golden_frame(g, want, sizeof want);
    if (n == 0 || n != len || memcmp(want, bytes, n) != 0)
        return 0;
    dc_frame_decoder d;
    dc_frame_decoder_init(&d, rx, sizeof rx);
    dc_frame f;
    int got = 0;
    size_t used = dc_frame_decoder_feed(&d, bytes, len, &f, &got);
    if (!got || used != len || f.type != g->msg.type || f.seq != g->seq)
        return 0;
    dc_msg m;
    dc_wire_dot dots[8];
    memset(&m, 0, sizeof m);
    m.u.dots.dots = dots;
    m.u.dots.dots_cap = 8;
    if (dc_wire_decode(f.type, f.payload, f.payload_len, &m) != DC_WIRE_OK)
        return 0;
    size_t m_len = 0;
    if (dc_wire_encode(&m, again, sizeof again, &m_len) != DC_WIRE_OK)
        return 0;
    return m_len == f.payload_len && memcmp(again, f.payload, m_len) == 0;
}

static int record_matches(const uint8_t *bytes, size_t len)
{
    if (len != golden_record_len || memcmp(bytes, golden_record, len) != 0)
        return 0;
    dc_calib got, want;
    golden_calib(&want);
    if (dc_calib_decode(bytes, len, &got) != DC_CALIB_OK)
        return 0;
    return got.fx == want.fx && got.fy == want.fy && got.cx == want.cx && got.cy == want.cy &&
           memcmp(got.dist, want.dist, sizeof want.dist) == 0 && got.has_pose && got.has_table &&
           memcmp(got.rotation, want.rotation, sizeof want.rotation) == 0 &&
           memcmp(got.table_data, want.table_data, 8u * GOLDEN_TABLE_NX * GOLDEN_TABLE_NY) == 0 &&
           strcmp(got.serial, want.serial) == 0;
}

static void test_every_vector_matches(void **state)
{
    (void)state;
    static uint8_t bytes[MAX_VECTOR];
    int failed = 0;
    for (int i = 0; i < GOLDEN_COUNT; i++) {
        long n = dc_test_read_vector(cases[i].file, bytes, sizeof bytes);
        if (n < 0 || !vector_matches(&cases[i], bytes, (size_t)n)) {
            print_error("vector %s: missing or differs from the golden message\n", cases[i].file);
            failed++;
        }
    }
    long n = dc_test_read_vector("calib_record.bin", bytes, sizeof bytes);
    if (n < 0 || !record_matches(bytes, (size_t)n)) {
        print_error("vector calib_record.bin: missing or differs from the golden record\n");
        failed++;
    }
    assert_int_equal(failed, 0);
}

/* Any single changed byte, anywhere in any vector, must be caught. */
static void test_one_changed_byte_is_caught(void **state)
{
    (void)state;
    static uint8_t bytes[MAX_VECTOR];
    long checked = 0;
    for (int i = 0; i <= GOLDEN_COUNT; i++) {
        long n;
        if (i < GOLDEN_COUNT) {
            n = (long)golden_frame(&cases[i], bytes, sizeof bytes);
        } else {
            n = (long)golden_record_len;
            memcpy(bytes, golden_record, golden_record_len);
        }
        assert_true(n > 0);
        for (long at = 0; at < n; at++) {
            for (int flip = 0; flip < 2; flip++) {
                uint8_t mask = flip ? 0xFF : (uint8_t)(1u << (at % 8));
                bytes[at] ^= mask;
                int ok = i < GOLDEN_COUNT ? vector_matches(&cases[i], bytes, (size_t)n)
                                          : record_matches(bytes, (size_t)n);
                bytes[at] ^= mask;
                assert_false(ok);
                checked++;
            }
        }
        /* ...and the unchanged bytes still match. */
        assert_true(i < GOLDEN_COUNT ? vector_matches(&cases[i], bytes, (size_t)n)
                                     : record_matches(bytes, (size_t)n));
    }
    print_message("%ld single-byte changes, all caught\n", checked);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_vector_matches),
        cmocka_unit_test(test_one_changed_byte_is_caught),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
