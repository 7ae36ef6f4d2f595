/* The target spec parser: the DESIGN.md examples, the board layouts, and
 * error messages that name the bad part. */
#include "tests/c/test_util.h"

#include "common/target.h"

static dc_target parse_ok(const char *spec)
{
    dc_target t;
    char err[DC_TARGET_ERR_MAX];
    int rc = dc_target_parse(spec, strlen(spec), &t, err, sizeof err);
    if (rc != 0)
        fail_msg("'%s' rejected: %s", spec, err);
    assert_int_equal(dc_target_validate(&t), 0);
    return t;
}

static void expect_error(const char *spec, const char *message)
{
    dc_target t;
    char err[DC_TARGET_ERR_MAX];
    memset(err, 'x', sizeof err);
    assert_int_equal(dc_target_parse(spec, strlen(spec), &t, err, sizeof err), -1);
    assert_non_null(memchr(err, '\0', sizeof err));
    if (strstr(err, message) == NULL)
        fail_msg("'%s': got \"%s\", want it to contain \"%s\"", spec, err, message);
}

static void test_design_examples(void **state)
{
    (void)state;
    dc_target t = parse_ok("dots:8x6:24:d9.6");
    assert_int_equal(t.kind, DC_GRID_SYMMETRIC);
    assert_int_equal(t.cols, 8);
    assert_int_equal(t.rows, 6);
    assert_int_equal(t.pitch_um, 24000);
    assert_int_equal(t.diameter_um, 9600);
    assert_int_equal(t.has_marker, 0);
    t = parse_ok("dots:10x10:25.4:marker");
    assert_int_equal(t.pitch_um, 25400);
    assert_int_equal(t.has_marker, 1);
    assert_int_equal(t.diameter_um, 0);
    t = parse_ok("adots:4x11:20");
    assert_int_equal(t.kind, DC_GRID_ASYMMETRIC);
    assert_int_equal(dc_target_dot_count(&t), 44);
    t = parse_ok("dots:2x2:0.002:d0.001");
    assert_int_equal(t.pitch_um, 2);
    assert_int_equal(t.diameter_um, 1);
    t = parse_ok("dots:5x4:30:d10:marker");
    assert_true(t.has_marker && t.diameter_um == 10000);
}

static void test_object_points(void **state)
{
    (void)state;
    int32_t x, y;
    dc_target t = parse_ok("dots:8x6:24");
    dc_target_object_point(&t, 2, 5, &x, &y);
    assert_int_equal(x, 120000);
    assert_int_equal(y, 48000);
    /* OpenCV's asymmetric layout: ((2j + i % 2) * pitch, i * pitch) */
    t = parse_ok("adots:4x11:20");
    dc_target_object_point(&t, 0, 3, &x, &y);
    assert_int_equal(x, 120000);
    assert_int_equal(y, 0);
    dc_target_object_point(&t, 1, 0, &x, &y);
    assert_int_equal(x, 20000);
    assert_int_equal(y, 20000);
    dc_target_object_point(&t, 10, 3, &x, &y);
    assert_int_equal(x, 120000);
    assert_int_equal(y, 200000);
}

static void test_errors_name_the_bad_part(void **state)
{
    (void)state;
    expect_error("dots:9x:30", "expected ROWS after 'x'");
    expect_error("dot:9x6:30", "'dots:' or 'adots:'");
    expect_error("dots:x6:30", "expected COLS");
    expect_error("dots:9y6:30", "expected 'x' after COLS");
    expect_error("dots:9x6", "expected ':' after ROWS");
    expect_error("dots:9x6:", "expected PITCH");
    expect_error("dots:1x6:30", "COLS must be at least 2");
    expect_error("dots:101x6:30", "COLS is over the maximum");
    expect_error("dots:100x100:30", "over the maximum of 2048 dots");
    expect_error("dots:9x6:30.", "PITCH needs digits after the decimal point");
    expect_error("dots:9x6:1.2345", "more than 3 decimals");
    expect_error("dots:9x6:1001", "PITCH is over the maximum");
    expect_error("dots:9x6:0", "PITCH must be greater than 0");
    expect_error("dots:9x6:30:d30", "DIAMETER must be smaller than PITCH");
    expect_error("dots:9x6:30:d5:d6", "diameter given twice");
    expect_error("adots:4x11:20:marker", "'marker' is only for symmetric");
    expect_error("dots:9x6:30:mark", "expected 'dDIAMETER' or 'marker'");
    expect_error("dots:9x6:30:markers", "expected 'dDIAMETER' or 'marker'");
    expect_error("dots:9x6:30:marker:d5", "'marker' must be the last option"); /* grammar order */
    expect_error("dots:9x6:30:d5:marker:marker", "'marker' must be the last option");
    expect_error("dots:9x6:30;d5", "unexpected ';' after PITCH");
    expect_error("dots:9x6:30 ", "unexpected ' ' after PITCH");
    expect_error("dots:9x6:30.5.5", "unexpected '.' after PITCH");
    expect_error("dots:9x6:30:d5x", "unexpected 'x' after DIAMETER");
    expect_error("dots:9x6:30\t", "unexpected '?' after PITCH");
    expect_error("dots:9x6:30:d", "expected DIAMETER in mm after 'd'");
    expect_error("dots:9x6:30:codes", "or 'coded' after ':'");
    expect_error("dots:8x6:20:d9:coded:marker", "'coded' must be the last option");
    expect_error("dots:8x6:20:d9:marker:coded", "'marker' must be the last option");
    expect_error("dots:8x6:20:coded", "a coded board needs dDIAMETER");
    expect_error("adots:8x6:20:d9:coded", "'coded' is only for symmetric");
    expect_error("dots:3x6:20:d9:coded", "at least 4x4");
    expect_error("dots:8x3:20:d9:coded", "at least 4x4");
    expect_error("dots:31x6:20:d9:coded", "at most 30x20 (or 20x30)");
    expect_error("dots:21x21:20:d9:coded", "at most 30x20 (or 20x30)");
    expect_error("dots:8x6:20:d9.334:coded", "at most 7/15 of PITCH");
    expect_error("dots:9x6:30:d1:marker:extra:too:long:for:the:parser:to:accept:at:all", "longer than 64");
}

static void test_length_is_respected_and_err_is_bounded(void **state)
{
    (void)state;
    dc_target t;
    char err[8];
    /* Only the first len bytes count: "dots:8x6:24" followed by garbage. */
    const char *s = "dots:8x6:24GARBAGE";
    assert_int_equal(dc_target_parse(s, 11, &t, err, sizeof err), 0);
    assert_int_equal(dc_target_parse(s, strlen(s), &t, err, sizeof err), -1);
    assert_int_equal(strlen(err), sizeof err - 1); /* truncated, still terminated */
    assert_int_equal(dc_target_parse(s, 11, NULL, err, sizeof err), -1);
    assert_int_equal(dc_target_parse(NULL, 0, &t, NULL, 0), -1);
}

static void test_format_round_trips(void **state)
{
    (void)state;
    const char *specs[] = {"dots:8x6:24:d9.6", "dots:10x10:25.4:marker", "adots:4x11:20", "dots:3x2:0.125:d0.05",
                           "adots:100x20:999.999:d999.998", "dots:30x20:999.999:d466.666:coded"};
    for (size_t i = 0; i < sizeof specs / sizeof specs[0]; i++) {
        dc_target t = parse_ok(specs[i]), back;
        char buf[DC_TARGET_SPEC_MAX + 1];
        int n = dc_target_format(&t, buf, sizeof buf);
        assert_int_equal(n, (int)strlen(specs[i]));
        assert_string_equal(buf, specs[i]);
        assert_int_equal(dc_target_parse(buf, (size_t)n, &back, NULL, 0), 0);
        assert_memory_equal(&back, &t, sizeof t);
        assert_int_equal(dc_target_format(&t, buf, (size_t)n), -1); /* no room for the NUL */
    }
}

static void test_coded_boards_parse(void **state)
{
    (void)state;
    dc_target t = parse_ok("dots:30x20:20:d9.333:coded");
    assert_int_equal(t.coded, 1);
    assert_int_equal(t.diameter_um, 9333);
    t = parse_ok("dots:20x30:20:d9:coded");
    assert_int_equal(t.cols, 20);
    t = parse_ok("dots:4x4:10:d1:coded");
    assert_int_equal(t.coded, 1);
    assert_int_equal(parse_ok("dots:8x6:20:d9").coded, 0);
    char buf[DC_TARGET_SPEC_MAX + 1];
    t = parse_ok("dots:12x9:15.50:d7.000:coded");
    assert_int_equal(dc_target_format(&t, buf, sizeof buf), (int)strlen("dots:12x9:15.5:d7:coded"));
    assert_string_equal(buf, "dots:12x9:15.5:d7:coded");
}

/* base with one field set to value must fail validation; a macro, as the
 * field is a name. */
#define ASSERT_INVALID_WITH(base, field, value)                                                                \
    do {                                                                                                       \
        dc_target broken_ = (base);                                                                            \
        broken_.field = (value);                                                                               \
        assert_int_equal(dc_target_validate(&broken_), -1);                                                    \
    } while (0)

static void test_validate_rejects_broken_structs(void **state)
{
    (void)state;
    const dc_target good = parse_ok("dots:8x6:24:d9.6");
    ASSERT_INVALID_WITH(good, kind, (dc_grid_kind)7);
    ASSERT_INVALID_WITH(good, cols, 1);
    ASSERT_INVALID_WITH(good, pitch_um, 0);
    ASSERT_INVALID_WITH(good, diameter_um, good.pitch_um);
    ASSERT_INVALID_WITH(parse_ok("adots:4x11:20"), has_marker, 1);
    assert_int_equal(dc_target_validate(NULL), -1);
    const dc_target coded = parse_ok("dots:8x6:20:d9:coded");
    ASSERT_INVALID_WITH(coded, coded, 2);
    ASSERT_INVALID_WITH(coded, diameter_um, 0);
    ASSERT_INVALID_WITH(coded, has_marker, 1);
    ASSERT_INVALID_WITH(coded, cols, 31);
    ASSERT_INVALID_WITH(coded, diameter_um, 9334);
    ASSERT_INVALID_WITH(coded, kind, DC_GRID_ASYMMETRIC);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_design_examples),
    cmocka_unit_test(test_object_points),
    cmocka_unit_test(test_errors_name_the_bad_part),
    cmocka_unit_test(test_length_is_respected_and_err_is_bounded),
    cmocka_unit_test(test_format_round_trips),
    cmocka_unit_test(test_validate_rejects_broken_structs),
    cmocka_unit_test(test_coded_boards_parse))
