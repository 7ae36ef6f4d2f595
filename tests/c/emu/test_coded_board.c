/* The renderer on coded boards: every dot drawn with its own diameter (the
 * big ones of common/coded.h at 1.5x), in the truth and in the image. */
#include "tests/c/test_util.h"

#include "tests/c/emu/render_fixture.h"

#include <math.h>

#include "common/coded.h"
#include "firmware/hal/emu/render/render.h"
#include "firmware/hal/emu/render/truth.h"

#define W 640
#define H 480

static void test_coded_board_radii(void **state)
{
    (void)state;
    dc_emu_board bd;
    emu_test_board("dots:12x9:20:d9:coded", &bd);
    assert_true(fabs(bd.radius_mm - 4.5) < 1e-12 && fabs(bd.big_radius_mm - 6.75) < 1e-12);
    assert_true(fabs(bd.max_radius_mm - 6.75) < 1e-12);
    int big = 0;
    for (int32_t r = 0; r < 9; r++)
        for (int32_t c = 0; c < 12; c++) {
            double want = dc_coded_bit(12, 9, r, c) ? 6.75 : 4.5;
            assert_true(fabs(dc_emu_board_dot_radius(&bd, r, c) - want) < 1e-12);
            big += dc_coded_bit(12, 9, r, c);
        }
    assert_true(big > 10 && big < 98);
    /* A plain board of the same spec has no big dots. */
    emu_test_board("dots:12x9:20:d9", &bd);
    assert_true(fabs(dc_emu_board_dot_radius(&bd, 0, 0) - 4.5) < 1e-12 && fabs(bd.max_radius_mm - 4.5) < 1e-12);
}

/* Dark area (in pixels) around a dot centre, from the noise-free image. */
static double dark_area(const float *img, double u, double v, double reach, double dark, double bright)
{
    double sum = 0;
    for (int32_t y = (int32_t)(v - reach); y <= (int32_t)(v + reach); y++)
        for (int32_t x = (int32_t)(u - reach); x <= (int32_t)(u + reach); x++)
            if (x >= 0 && y >= 0 && x < W && y < H)
                sum += (bright - img[(size_t)y * W + (size_t)x]) / (bright - dark);
    return sum;
}

static void test_rendered_dots_have_their_own_sizes(void **state)
{
    (void)state;
    dc_emu_camera cam = {W, H, 800.0, 800.0, 319.5, 239.5, 0.0, {0}, 0};
    dc_renderer *r = emu_test_renderer(&cam);
    dc_emu_board bd;
    emu_test_board("dots:12x9:20:d9:coded", &bd);
    double rv[3] = {0, 0, 0}, tv[3] = {-110.0, -80.0, 400.0};
    dc_emu_pose pose;
    dc_emu_pose_from_rvec(rv, tv, &pose);
    dc_render_params p = emu_test_clean_params(0.0);
    static float img[W * H];
    char err[160];
    assert_int_equal(dc_render_board_float(r, &bd, &pose, &p, img, err, sizeof err), 0);
    static dc_dot_truth truth[108];
    assert_int_equal(dc_truth_board(&cam, &bd, &pose, truth, 108), 108);
    /* 2 px / mm: a small dot is 9 px in radius, a big one 13.5 px, 40 px apart; the
     * integrated ink is the disc's area whatever the supersampling */
    for (int i = 0; i < 108; i++) {
        double rad_px = truth[i].radius_mm * 2.0;
        double area = dark_area(img, truth[i].u_contour, truth[i].v_contour, 18.0, p.dark, p.bright);
        double want = 3.141592653589793 * rad_px * rad_px;
        if (fabs(area - want) > 0.01 * want)
            fail_msg("dot (%d, %d): %.2f px^2 of ink, want %.2f", truth[i].row, truth[i].col, area, want);
        double expect_r = dc_coded_bit(12, 9, truth[i].row, truth[i].col) ? 6.75 : 4.5;
        assert_true(fabs(truth[i].radius_mm - expect_r) < 1e-12);
        assert_true(fabs(truth[i].major - 2 * rad_px) < 1e-6);
    }
    dc_renderer_destroy(r);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_coded_board_radii),
    cmocka_unit_test(test_rendered_dots_have_their_own_sizes))
