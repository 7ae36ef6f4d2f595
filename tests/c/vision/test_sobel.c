/* Gradient: ramps give the kernel gain, row and point versions agree, and the
 * documented bound holds. */
#include "tests/c/test_util.h"

#include "firmware/vision/sobel.h"

enum { W = 40, H = 30 };

static uint8_t pixels[W * H];
static int16_t smooth[W], deriv[W], gx[W], gy[W];
static uint32_t mag2[W];

static void ramps_give_gain_128_along_their_direction(void **state)
{
    (void)state;
    dc_image img;
    assert_int_equal(dc_image_init(&img, W, H, W, pixels), 0);
    dc_sobel_scratch sc = {smooth, deriv};
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            pixels[y * W + x] = (uint8_t)(3 * x);
    dc_sobel_row(&img, 10, &sc, gx, gy, mag2);
    for (int x = 2; x < W - 2; x++) {
        assert_int_equal(gx[x], 3 * 128); /* brighter towards +x: gx > 0 */
        assert_int_equal(gy[x], 0);
        assert_int_equal(mag2[x], 384u * 384u);
    }
    assert_int_equal(gx[0], 0);
    assert_int_equal(gx[W - 1], 0);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            pixels[y * W + x] = (uint8_t)(200 - 5 * y);
    int32_t px, py;
    dc_sobel_at(&img, 20, 15, &px, &py);
    assert_int_equal(px, 0);
    assert_int_equal(py, -5 * 128);
}

static void row_and_point_versions_agree(void **state)
{
    (void)state;
    uint32_t s = 12345;
    for (int i = 0; i < W * H; i++) {
        s = s * 1103515245u + 12345u;
        pixels[i] = (uint8_t)(s >> 24);
    }
    dc_image img;
    assert_int_equal(dc_image_init(&img, W, H, W, pixels), 0);
    dc_sobel_scratch sc = {smooth, deriv};
    for (int y = DC_SOBEL_MARGIN; y < H - DC_SOBEL_MARGIN; y++) {
        dc_sobel_row(&img, y, &sc, gx, gy, mag2);
        for (int x = DC_SOBEL_MARGIN; x < W - DC_SOBEL_MARGIN; x++) {
            int32_t px, py;
            dc_sobel_at(&img, x, y, &px, &py);
            assert_int_equal(px, gx[x]);
            assert_int_equal(py, gy[x]);
            assert_int_equal(mag2[x], (uint32_t)(px * px + py * py));
        }
    }
}

/* Next to the frame's edge the row version reads the outermost row or column
 * again: its numbers are dc_sobel_at's on the image padded by 2 px of
 * replicated pixels, down to the second row and column; the outermost ones
 * get no gradient. */
static void border_gradients_come_from_replicated_pixels(void **state)
{
    (void)state;
    enum { PW = W + 4, PH = H + 4 };
    static uint8_t padded[PW * PH];
    uint32_t s = 777;
    for (int i = 0; i < W * H; i++) {
        s = s * 1103515245u + 12345u;
        pixels[i] = (uint8_t)(s >> 24);
    }
    for (int y = 0; y < PH; y++)
        for (int x = 0; x < PW; x++) {
            int sx = x - 2 < 0 ? 0 : (x - 2 >= W ? W - 1 : x - 2);
            int sy = y - 2 < 0 ? 0 : (y - 2 >= H ? H - 1 : y - 2);
            padded[y * PW + x] = pixels[sy * W + sx];
        }
    dc_image img, pimg;
    assert_int_equal(dc_image_init(&img, W, H, W, pixels), 0);
    assert_int_equal(dc_image_init(&pimg, PW, PH, PW, padded), 0);
    dc_sobel_scratch sc = {smooth, deriv};
    for (int y = 0; y < H; y++) {
        dc_sobel_row(&img, y, &sc, gx, gy, mag2);
        assert_int_equal(mag2[0], 0);
        assert_int_equal(mag2[W - 1], 0);
        for (int x = 1; x < W - 1; x++) {
            int32_t px, py;
            dc_sobel_at(&pimg, x + 2, y + 2, &px, &py);
            assert_int_equal(px, gx[x]);
            assert_int_equal(py, gy[x]);
            assert_int_equal(mag2[x], (uint32_t)(px * px + py * py));
        }
    }
}

static void extreme_steps_stay_within_the_bound(void **state)
{
    (void)state;
    dc_image img;
    assert_int_equal(dc_image_init(&img, W, H, W, pixels), 0);
    /* A checkerboard of 2-px cells in both directions maximises neither; a
     * diagonal step from 0 to 255 is close to the worst case. */
    int32_t worst = 0;
    for (int shift = 0; shift < 4; shift++) {
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++)
                pixels[y * W + x] = (x + y > 30 + shift) ? 255 : 0;
        for (int y = 2; y < H - 2; y++)
            for (int x = 2; x < W - 2; x++) {
                int32_t px, py;
                dc_sobel_at(&img, x, y, &px, &py);
                assert_true(px <= DC_SOBEL_MAX && px >= -DC_SOBEL_MAX);
                assert_true(py <= DC_SOBEL_MAX && py >= -DC_SOBEL_MAX);
                worst = px > worst ? px : worst;
            }
    }
    assert_true(worst > DC_SOBEL_MAX / 2); /* the bound is not loose by much */
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            pixels[y * W + x] = x >= 20 ? 255 : 0;
    int32_t px, py;
    dc_sobel_at(&img, 20, 10, &px, &py);
    assert_int_equal(px, DC_SOBEL_MAX); /* a vertical 0 -> 255 step is the maximum */
    assert_int_equal(py, 0);
}

DC_TEST_MAIN(
    cmocka_unit_test(ramps_give_gain_128_along_their_direction),
    cmocka_unit_test(row_and_point_versions_agree),
    cmocka_unit_test(border_gradients_come_from_replicated_pixels),
    cmocka_unit_test(extreme_steps_stay_within_the_bound))
