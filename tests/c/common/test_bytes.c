/* Little-endian helpers and the bounded reader/writer. */
#include "tests/c/test_util.h"

#include "common/bytes.h"

static void test_little_endian_layout(void **state)
{
    (void)state;
    uint8_t b[8];
    dc_put_u16le(b, 0x1234);
    assert_true(b[0] == 0x34 && b[1] == 0x12);
    dc_put_u32le(b, 0xA1B2C3D4u);
    assert_true(b[0] == 0xD4 && b[1] == 0xC3 && b[2] == 0xB2 && b[3] == 0xA1);
    dc_put_u64le(b, 0x0102030405060708ull);
    for (int i = 0; i < 8; i++)
        assert_int_equal(b[i], 8 - i);
    assert_int_equal(dc_get_u64le(b), 0x0102030405060708ull);
    const uint8_t neg[4] = {0xFE, 0xFF, 0xFF, 0xFF};
    assert_int_equal((int32_t)dc_get_u32le(neg), -2);
    assert_int_equal(dc_get_u16le(neg), 0xFFFE);
}

static void test_writer_is_sticky_on_overflow(void **state)
{
    (void)state;
    uint8_t buf[6];
    dc_writer w;
    dc_writer_init(&w, buf, sizeof buf);
    dc_writer_u32(&w, 1);
    dc_writer_u32(&w, 2); /* does not fit */
    dc_writer_u8(&w, 3);  /* would fit, but the writer has failed */
    assert_true(w.overflow);
    assert_int_equal(w.len, 4);
    dc_writer_init(&w, NULL, 100);
    dc_writer_u8(&w, 1);
    assert_true(w.overflow);
}

static void test_reader_is_sticky_on_overrun(void **state)
{
    (void)state;
    const uint8_t data[5] = {1, 2, 3, 4, 5};
    dc_reader r;
    dc_reader_init(&r, data, sizeof data);
    assert_int_equal(dc_reader_u16(&r), 0x0201);
    assert_int_equal(dc_reader_left(&r), 3);
    assert_int_equal(dc_reader_u32(&r), 0); /* only 3 left */
    assert_true(r.overrun);
    assert_int_equal(dc_reader_u8(&r), 0);
    assert_int_equal(dc_reader_left(&r), 0);
    dc_reader_init(&r, data, sizeof data);
    assert_null(dc_reader_take(&r, SIZE_MAX));
}

static void test_utf8_rules(void **state)
{
    (void)state;
    const struct {
        const char *s;
        int ok;
    } cases[] = {
        {"plain ascii", 1},        {"\xC2\xB0", 1},         {"\xE2\x82\xAC", 1},       {"\xF0\x9F\x98\x80", 1},
        {"\xF4\x8F\xBF\xBF", 1},   {"\xC1\xBF", 0},         {"\xE0\x9F\xBF", 0},       {"\xF0\x8F\xBF\xBF", 0},
        {"\xED\xB0\x80", 0},       {"\xF4\x90\x80\x80", 0}, {"\x80", 0},               {"\xC2", 0},
        {"\xE2\x82", 0},           {"\xFF", 0},             {"\xC2\x41", 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        assert_int_equal(dc_utf8_valid((const uint8_t *)cases[i].s, strlen(cases[i].s)), cases[i].ok);
    assert_int_equal(dc_utf8_valid((const uint8_t *)"a\0b", 3), 0); /* NUL is not allowed */
    assert_int_equal(dc_utf8_valid(NULL, 0), 1);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_little_endian_layout),
    cmocka_unit_test(test_writer_is_sticky_on_overflow),
    cmocka_unit_test(test_reader_is_sticky_on_overrun),
    cmocka_unit_test(test_utf8_rules))
