/* The calibration record: round trip, every validation error by name, and
 * the camera-side bilinear undistortion against an exactly known field. */
#include "tests/c/test_util.h"

#include "common/crc32c.h"
#include "tests/c/common/golden.h"

static uint8_t rec[DC_CALIB_MAX_SIZE];

static size_t encode_golden(dc_calib *c, dc_calib_status want)
{
    size_t n = 0;
    assert_int_equal(dc_calib_encode(c, rec, sizeof rec, &n), want);
    return n;
}

/* Rewrites the CRC after a deliberate edit, so a later check is reached. */
static void reseal(uint8_t *r, size_t len) { dc_put_u32le(r + len - 4, dc_crc32c(r, len - 4)); }

static void test_round_trip_keeps_every_field(void **state)
{
    (void)state;
    dc_calib c, back;
    golden_calib(&c);
    size_t n = encode_golden(&c, DC_CALIB_OK);
    assert_int_equal(n, dc_calib_encoded_size(&c));
    assert_int_equal(n, 160 + 8 + 60 + 8 + 8 + 8 * GOLDEN_TABLE_NX * GOLDEN_TABLE_NY + 4);
    assert_int_equal(dc_calib_decode(rec, n, &back), DC_CALIB_OK);
    assert_int_equal(back.sequence, 7);
    assert_string_equal(back.serial, "DC-0001");
    assert_int_equal(back.width, 640);
    assert_int_equal(back.height, 480);
    assert_int_equal(back.model, DC_CALIB_MODEL_RATIONAL8);
    assert_true(back.fx == c.fx && back.fy == c.fy && back.cx == c.cx && back.cy == c.cy && back.skew == c.skew);
    assert_memory_equal(back.dist, c.dist, sizeof c.dist);
    assert_memory_equal(back.rotation, c.rotation, sizeof c.rotation);
    assert_memory_equal(back.translation_mm, c.translation_mm, sizeof c.translation_mm);
    assert_int_equal(back.table_step_px, 64);
    assert_memory_equal(back.table_data, golden_table_bytes, sizeof golden_table_bytes);
    assert_int_equal(dc_calib_stored_crc(rec, n), dc_crc32c(rec, n - 4));
    /* 800.5 px is exactly 800.5 * 2^32 in Q32.32 */
    assert_true(back.fx == (int64_t)1601 << 31);
}

static void test_optional_sections_are_optional(void **state)
{
    (void)state;
    dc_calib c, back;
    golden_calib(&c);
    c.has_pose = 0;
    c.has_table = 0;
    c.model = DC_CALIB_MODEL_OPENCV5;
    memset(c.dist + 5, 0, 3 * sizeof c.dist[0]);
    size_t n = encode_golden(&c, DC_CALIB_OK);
    assert_int_equal(n, 164);
    assert_int_equal(dc_calib_decode(rec, n, &back), DC_CALIB_OK);
    assert_false(back.has_pose);
    assert_false(back.has_table);
    dc_q16 u, v;
    assert_int_equal(dc_calib_undistort(&back, 0, 0, &u, &v), -1);
}

static void test_header_errors(void **state)
{
    (void)state;
    dc_calib c;
    golden_calib(&c);
    size_t n = encode_golden(&c, DC_CALIB_OK);
    assert_int_equal(dc_calib_validate(NULL, n), DC_CALIB_E_ARG);
    assert_int_equal(dc_calib_validate(rec, 100), DC_CALIB_E_SHORT);
    assert_int_equal(dc_calib_validate(rec, n - 1), DC_CALIB_E_LENGTH);
    rec[0] ^= 1;
    assert_int_equal(dc_calib_validate(rec, n), DC_CALIB_E_MAGIC);
    rec[0] ^= 1;
    rec[4] = 2;
    assert_int_equal(dc_calib_validate(rec, n), DC_CALIB_E_VERSION);
    rec[4] = 1;
    rec[200] ^= 0x10;
    assert_int_equal(dc_calib_validate(rec, n), DC_CALIB_E_CRC);
    rec[200] ^= 0x10;
    rec[6] = 1;
    reseal(rec, n);
    assert_int_equal(dc_calib_validate(rec, n), DC_CALIB_E_RESERVED);
    rec[6] = 0;
    reseal(rec, n);
    assert_int_equal(dc_calib_validate(rec, n), DC_CALIB_OK);
    /* serial: not NUL-padded after its end */
    rec[16 + 20] = 'x';
    reseal(rec, n);
    assert_int_equal(dc_calib_validate(rec, n), DC_CALIB_E_SERIAL);
    rec[16 + 20] = 0;
    rec[16 + 1] = 0xC3; /* a lone UTF-8 lead byte */
    reseal(rec, n);
    assert_int_equal(dc_calib_validate(rec, n), DC_CALIB_E_SERIAL);
}

static void test_range_errors(void **state)
{
    (void)state;
    dc_calib c;
    golden_calib(&c);
    c.serial[0] = '\0';
    encode_golden(&c, DC_CALIB_E_SERIAL);
    golden_calib(&c);
    c.width = 0;
    encode_golden(&c, DC_CALIB_E_IMAGE_SIZE);
    golden_calib(&c);
    c.height = DC_IMAGE_MAX_HEIGHT + 1;
    encode_golden(&c, DC_CALIB_E_IMAGE_SIZE);
    golden_calib(&c);
    c.model = 3;
    encode_golden(&c, DC_CALIB_E_MODEL);
    golden_calib(&c);
    c.fx = 0;
    encode_golden(&c, DC_CALIB_E_FOCAL);
    golden_calib(&c);
    c.fy = c.fx * 5; /* 5:1 aspect */
    encode_golden(&c, DC_CALIB_E_FOCAL);
    golden_calib(&c);
    c.cx = -Q32(161, 1); /* a quarter of 640 is 160 */
    encode_golden(&c, DC_CALIB_E_PRINCIPAL);
    golden_calib(&c);
    c.cx = -Q32(160, 1);
    encode_golden(&c, DC_CALIB_OK);
    golden_calib(&c);
    c.cy = Q32(601, 1);
    encode_golden(&c, DC_CALIB_E_PRINCIPAL);
    golden_calib(&c);
    c.skew = c.fx + 1;
    encode_golden(&c, DC_CALIB_E_SKEW);
    golden_calib(&c);
    c.model = DC_CALIB_MODEL_OPENCV5; /* k4..k6 of the golden record are not zero */
    encode_golden(&c, DC_CALIB_E_DIST);
}

static void test_pose_errors(void **state)
{
    (void)state;
    dc_calib c;
    golden_calib(&c);
    c.rotation[0] = DC_Q30_ONE; /* two rows now share a direction */
    encode_golden(&c, DC_CALIB_E_POSE);
    golden_calib(&c);
    c.rotation[8] = -DC_Q30_ONE; /* a reflection: det -1 */
    encode_golden(&c, DC_CALIB_E_POSE);
    golden_calib(&c);
    c.translation_mm[2] = -Q32(1, 1); /* plane behind the camera */
    encode_golden(&c, DC_CALIB_E_POSE);
    /* A real rotation with rounding in every entry passes: 30 degrees about x. */
    golden_calib(&c);
    const dc_q30 r[9] = {DC_Q30_ONE, 0, 0, 0, 929887697, -536870912, 0, 536870912, 929887697};
    memcpy(c.rotation, r, sizeof r);
    encode_golden(&c, DC_CALIB_OK);
}

static void test_table_and_section_errors(void **state)
{
    (void)state;
    dc_calib c;
    golden_calib(&c);
    c.table_step_px = 48; /* not a power of two */
    encode_golden(&c, DC_CALIB_E_TABLE);
    golden_calib(&c);
    c.table_nodes_x = 10; /* 9 * 64 = 576 < 639: the table does not cover the image */
    encode_golden(&c, DC_CALIB_E_TABLE);
    golden_calib(&c);
    c.table_nodes_x = 300;
    c.table_nodes_y = 300;
    size_t n = 0;
    assert_int_equal(dc_calib_encode(&c, rec, sizeof rec, &n), DC_CALIB_E_TABLE);
    /* an offset larger than the image */
    golden_calib(&c);
    static uint8_t table[sizeof golden_table_bytes];
    memcpy(table, golden_table_bytes, sizeof table);
    dc_put_u32le(table + 8, (uint32_t)(641 * DC_Q16_ONE));
    c.table_data = table;
    encode_golden(&c, DC_CALIB_E_TABLE);
    /* sections out of order: swap the tags of pose and table */
    golden_calib(&c);
    n = encode_golden(&c, DC_CALIB_OK);
    size_t table_at = 160 + 8 + 60;
    dc_put_u16le(rec + 160, 2);
    dc_put_u16le(rec + table_at, 1);
    reseal(rec, n);
    assert_int_not_equal(dc_calib_validate(rec, n), DC_CALIB_OK);
    /* a section longer than the record */
    n = encode_golden(&c, DC_CALIB_OK);
    dc_put_u32le(rec + 164, 100000);
    reseal(rec, n);
    assert_int_equal(dc_calib_validate(rec, n), DC_CALIB_E_SECTION);
    /* an unknown later section is skipped, for forward compatibility */
    c.has_table = 0;
    n = encode_golden(&c, DC_CALIB_OK);
    uint8_t *end = rec + n - 4;
    dc_put_u16le(end, 9);
    dc_put_u16le(end + 2, 0);
    dc_put_u32le(end + 4, 4);
    memcpy(end + 8, "abcd", 4);
    n += 12;
    dc_put_u32le(rec + 8, (uint32_t)n);
    reseal(rec, n);
    assert_int_equal(dc_calib_validate(rec, n), DC_CALIB_OK);
    assert_int_equal(dc_calib_encode(&c, rec, 100, &n), DC_CALIB_E_SPACE);
}

/* Node offsets of an affine field, which bilinear interpolation (and its
 * extrapolation from the border cells) reproduces exactly. */
static void test_undistort_is_exact_for_affine_fields(void **state)
{
    (void)state;
    enum { NX = 11, NY = 9, STEP = 64 };
    static uint8_t table[NX * NY * 8];
    /* du = (3u + v) / 256, dv = 2 - u / 128 (px) at node pixel (u, v) */
    for (int j = 0; j < NY; j++)
        for (int i = 0; i < NX; i++) {
            int64_t u = (int64_t)i * STEP, v = (int64_t)j * STEP;
            dc_put_u32le(table + 8 * (j * NX + i), (uint32_t)((3 * u + v) * DC_Q16_ONE / 256));
            dc_put_u32le(table + 8 * (j * NX + i) + 4, (uint32_t)(2 * DC_Q16_ONE - u * DC_Q16_ONE / 128));
        }
    dc_calib c, back;
    golden_calib(&c);
    c.table_data = table;
    size_t n = encode_golden(&c, DC_CALIB_OK);
    assert_int_equal(dc_calib_decode(rec, n, &back), DC_CALIB_OK);
    uint32_t x = 7;
    int64_t worst = 0;
    for (int k = 0; k < 2000; k++) {
        x = x * 1664525u + 1013904223u;
        dc_q16 u = (dc_q16)(x % (700u << 16)) - (30 << 16); /* some outside the table */
        x = x * 1664525u + 1013904223u;
        dc_q16 v = (dc_q16)(x % (540u << 16)) - (30 << 16);
        dc_q16 uu, vv;
        assert_int_equal(dc_calib_undistort(&back, u, v, &uu, &vv), 0);
        int64_t want_u = u + ((int64_t)3 * u + v) / 256;
        int64_t want_v = v + 2 * DC_Q16_ONE - (int64_t)u / 128;
        int64_t e = abs((int)(uu - want_u)) > abs((int)(vv - want_v)) ? abs((int)(uu - want_u))
                                                                        : abs((int)(vv - want_v));
        if (e > worst)
            worst = e;
    }
    print_message("undistort, affine field: worst error %lld / 65536 px\n", (long long)worst);
    assert_true(worst <= 2);
}

static void test_status_texts_are_distinct(void **state)
{
    (void)state;
    for (int a = 0; a >= DC_CALIB_E_TABLE; a--)
        for (int b = a - 1; b >= DC_CALIB_E_TABLE; b--)
            assert_string_not_equal(dc_calib_status_text((dc_calib_status)a), dc_calib_status_text((dc_calib_status)b));
}

DC_TEST_MAIN(
    cmocka_unit_test(test_round_trip_keeps_every_field),
    cmocka_unit_test(test_optional_sections_are_optional),
    cmocka_unit_test(test_header_errors),
    cmocka_unit_test(test_range_errors),
    cmocka_unit_test(test_pose_errors),
    cmocka_unit_test(test_table_and_section_errors),
    cmocka_unit_test(test_undistort_is_exact_for_affine_fields),
    cmocka_unit_test(test_status_texts_are_distinct))
