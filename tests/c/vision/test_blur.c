/* Binomial smoothing: the row passes and the whole-image reference. */
#include "tests/c/test_util.h"

#include "firmware/vision/blur.h"

static void column_pass_weights_rows_1_4_6_4_1(void **state)
{
    (void)state;
    uint8_t r[5][8];
    for (int k = 0; k < 5; k++)
        memset(r[k], 0, 8);
    for (int k = 0; k < 5; k++)
        r[k][k] = 1; /* column k holds a 1 in row k only */
    const uint8_t *rows[5] = {r[0], r[1], r[2], r[3], r[4]};
    int16_t out[8];
    dc_blur_column5_u8(rows, 8, out);
    const int16_t want[8] = {1, 4, 6, 4, 1, 0, 0, 0};
    assert_memory_equal(out, want, sizeof want);
}

static void column_pass_keeps_full_scale_without_overflow(void **state)
{
    (void)state;
    uint8_t white[16];
    memset(white, 255, sizeof white);
    const uint8_t *rows[5] = {white, white, white, white, white};
    int16_t out[16];
    dc_blur_column5_u8(rows, 16, out);
    for (int i = 0; i < 16; i++)
        assert_int_equal(out[i], 255 * DC_BLUR_GAIN);
}

static void row_pass_impulse_response_and_borders(void **state)
{
    (void)state;
    int16_t in[11] = {0}, out[11];
    in[5] = 100;
    dc_blur_row5_i16(in, 11, out);
    const int16_t want[11] = {0, 0, 0, 100, 400, 600, 400, 100, 0, 0, 0};
    assert_memory_equal(out, want, sizeof want);
    int16_t edge_in[6] = {7, 7, 7, 7, 7, 7}, edge_out[6];
    dc_blur_row5_i16(edge_in, 6, edge_out);
    assert_int_equal(edge_out[0], 0);
    assert_int_equal(edge_out[1], 0);
    assert_int_equal(edge_out[2], 7 * 16);
    assert_int_equal(edge_out[3], 7 * 16);
    assert_int_equal(edge_out[4], 0);
    assert_int_equal(edge_out[5], 0);
    int16_t tiny_in[3] = {1, 2, 3}, tiny_out[3] = {9, 9, 9};
    dc_blur_row5_i16(tiny_in, 3, tiny_out);
    assert_int_equal(tiny_out[0] | tiny_out[1] | tiny_out[2], 0);
}

static void image_blur_preserves_flat_and_spreads_an_impulse(void **state)
{
    (void)state;
    enum { W = 9, H = 9 };
    uint8_t src[W * H], dst[W * H];
    memset(src, 0, sizeof src);
    src[4 * W + 4] = 255;
    dc_image img;
    assert_int_equal(dc_image_init(&img, W, H, W, src), 0);
    dc_blur_image(&img, dst);
    /* 255 * 36 / 256 = 35.9 at the centre; weights 6*4/256 next to it. */
    assert_int_equal(dst[4 * W + 4], 36);
    assert_int_equal(dst[4 * W + 5], (255 * 24 + 128) >> 8);
    assert_int_equal(dst[3 * W + 4], (255 * 24 + 128) >> 8);
    assert_int_equal(dst[2 * W + 2], (255 * 1 + 128) >> 8);
    long total = 0;
    for (int i = 0; i < W * H; i++)
        total += dst[i];
    assert_true(total >= 250 && total <= 262); /* mass is kept up to rounding */
    memset(src, 77, sizeof src);
    dc_blur_image(&img, dst);
    for (int i = 0; i < W * H; i++)
        assert_int_equal(dst[i], 77);
}

DC_TEST_MAIN(
    cmocka_unit_test(column_pass_weights_rows_1_4_6_4_1),
    cmocka_unit_test(column_pass_keeps_full_scale_without_overflow),
    cmocka_unit_test(row_pass_impulse_response_and_borders),
    cmocka_unit_test(image_blur_preserves_flat_and_spreads_an_impulse))
