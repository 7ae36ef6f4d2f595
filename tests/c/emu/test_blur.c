/* The optics blur in the physical order (blur the irradiance, then let each
 * pixel integrate its area): the kernels against their closed forms, and a
 * rendered straight edge against the analytic continuous expectation. */
#include "tests/c/test_util.h"

#include "tests/c/emu/render_fixture.h"

#include <math.h>

#include "firmware/hal/emu/render/render_internal.h"
#include "firmware/hal/emu/render/truth.h"

/* Antiderivative of the standard normal cdf. */
static double psi(double z) { return z * 0.5 * erfc(-z / sqrt(2.0)) + 0.39894228040143267794 * exp(-0.5 * z * z); }

/* Integral over pixel k's box of B(x) = Phi((x + 1/2)/s) - Phi((x - 1/2)/s):
 * the box convolved with itself and G_sigma at k, in closed form. */
static double pixel_kernel(double k, double s)
{
    return s * (psi((k + 1.0) / s) - 2.0 * psi(k / s) + psi((k - 1.0) / s));
}

static void test_pixel_kernel_sums_to_one_is_symmetric_and_integrates_b(void **state)
{
    (void)state;
    char err[160];
    dc_emu_camera cam = {64, 48, 100.0, 100.0, 31.5, 23.5, 0.0, {0.0}, 0};
    dc_renderer *r = dc_renderer_create(&cam, err, sizeof err);
    assert_non_null(r);
    const double sigmas[] = {0.05, 0.3, 0.5, 0.8, 1.5, 3.7, 16.0};
    const int32_t sss[] = {1, 3, 8, 32};
    for (size_t si = 0; si < sizeof sigmas / sizeof sigmas[0]; si++)
        for (size_t qi = 0; qi < sizeof sss / sizeof sss[0]; qi++) {
            double s = sigmas[si];
            int32_t ss = sss[qi];
            dc_render_blur_prepare(r, s, ss);
            int32_t rad = r->blur_radius;
            assert_int_equal(rad, (int32_t)ceil(4.0 * s) + 1 > DC_BLUR_MAX_RADIUS ? DC_BLUR_MAX_RADIUS
                                                                                  : (int32_t)ceil(4.0 * s) + 1);
            double sum = 0.0, worst = 0.0;
            for (int32_t d = -rad; d <= rad; d++) {
                double k = r->blur_pixel[rad + d];
                sum += k;
                assert_true(k >= 0.0);
                assert_true(k == r->blur_pixel[rad - d]);
                worst = fmax(worst, fabs(k - pixel_kernel(d, s)));
            }
            assert_true(fabs(sum - 1.0) < 1e-6);
            /* The same for every cell position (the cells average to the pixel). */
            for (int32_t a = 0; a < ss; a++) {
                double cs = 0.0, m1 = 0.0, xa = -0.5 + (a + 0.5) / ss;
                for (int32_t d = -rad; d <= rad; d++) {
                    double k = r->blur_cell[(size_t)a * DC_BLUR_TAPS + rad + d];
                    cs += k;
                    m1 += k * d;
                    /* Mirror cell, mirror tap. */
                    assert_true(fabs(k - r->blur_cell[(size_t)(ss - 1 - a) * DC_BLUR_TAPS + rad - d]) < 1e-7);
                }
                assert_true(fabs(cs - 1.0) < 1e-6);
                /* A cell's light is centred on the cell (first moment x_a),
                 * up to the pixel lattice's aliasing, tiny for sigma >= 0.8
                 * (of order exp(-2 pi^2 sigma^2)) and, for wide blurs, the
                 * tails' cut. */
                if (s >= 0.8 && s <= 4.0)
                    assert_true(fabs(m1 - xa) < 1e-4);
            }
            /* Tails beyond ceil(4 sigma) + 1 are below 3.2e-5 of the light. */
            if (ss == 8)
                printf("sigma %.2f: pixel kernel radius %d, worst tap error vs closed form %.2e\n", s, rad, worst);
            assert_true(worst < 4e-5);
        }
    /* No blur: no radius. */
    dc_render_blur_prepare(r, 0.0, 8);
    assert_int_equal(r->blur_radius, 0);
    dc_renderer_destroy(r);
}

/* The board's right edge (vertical) and bottom edge (horizontal) in a
 * distortion-free fronto-parallel view over a black background, at nine
 * subpixel phases: each rendered pixel (as float radiance, before rounding)
 * against 255 times the integral over the pixel of Phi((edge - x) / sigma),
 * and the edge position fitted to the profile by least squares against the
 * truth. */
static void test_straight_edge_matches_continuous_blur(void **state)
{
    (void)state;
    char err[160];
    static const dc_emu_camera flat = {800, 600, 1000.0, 1000.0, 399.5, 299.5, 0.0, {0.0}, 0};
    dc_renderer *r = emu_test_renderer(&flat);
    dc_emu_board bd;
    emu_test_board("dots:2x2:40:d10", &bd);
    uint8_t *img = malloc((size_t)flat.width * flat.height);
    assert_non_null(img);
    const double sigmas[] = {0.5, 0.8, 1.5};
    for (int axis = 0; axis < 2; axis++)
        for (size_t si = 0; si < 3; si++) {
            double s = sigmas[si], worst = 0.0, worst_pos = 0.0;
            for (int n = 0; n < 9; n++) {
                double off = n / 9.0 + 0.037; /* px */
                double rv[3] = {0.0, 0.0, 0.0}, tv[3] = {-100.0, -20.0, 500.0};
                tv[axis] += off * 0.5;
                dc_emu_pose pose;
                dc_emu_pose_from_rvec(rv, tv, &pose);
                /* The edge's image position along the axis across it. */
                double edge = axis == 0 ? flat.cx + flat.fx * (bd.x_max + tv[0]) / tv[2]
                                        : flat.cy + flat.fy * (bd.y_max + tv[1]) / tv[2];
                dc_render_params p = emu_test_step_params(s);
                assert_int_equal(dc_render_board(r, &bd, &pose, &p, img, flat.width, err, sizeof err), 0);
                const float *sc = dc_renderer_scene(r);
                int32_t c0 = (int32_t)edge - 8, c1 = (int32_t)edge + 9;
                double num = 0.0, den = 0.0;
                for (int32_t along = 250; along < 330; along++)
                    for (int32_t c = c0; c <= c1; c++) {
                        double want = 255.0 * s * (psi((edge - (c - 0.5)) / s) - psi((edge - (c + 0.5)) / s));
                        size_t at = axis == 0 ? (size_t)along * flat.width + c : (size_t)c * flat.width + along;
                        double got = sc[at], diff = got - want;
                        worst = fmax(worst, fabs(diff));
                        /* d want / d edge = 255 (Phi((edge - c + 1/2)/s) - Phi((edge - c - 1/2)/s)) */
                        double der = 255.0 * 0.5 *
                                     (erfc(-(edge - c + 0.5) / (s * sqrt(2.0))) -
                                      erfc(-(edge - c - 0.5) / (s * sqrt(2.0))));
                        num += diff * der;
                        den += der * der;
                    }
                worst_pos = fmax(worst_pos, fabs(num / den)); /* one Gauss-Newton step from the truth */
            }
            printf("%s edge, blur %.1f: vs continuous optics worst %.4f grey, fitted edge within %.5f px\n",
                   axis == 0 ? "vertical" : "horizontal", s, worst, worst_pos);
            /* The old order (discrete Gaussian after pixel integration) is
             * off by up to 18 grey levels at blur 0.5 and 7 at 0.8. */
            assert_true(worst < 0.05);
            assert_true(worst_pos < 2e-4);
        }
    free(img);
    dc_renderer_destroy(r);
}

/* Blurring moves no light, and P = box (*) G_sigma is free of the pixel
 * grid's centroid bias: on tilted distortion-free views (each dot's image
 * exactly an ellipse), the light of a window around a dot is the same with
 * and without blur, and with blur its centroid is the ellipse's centre to
 * 1e-4 px (the lattice's aliasing at sigma 0.8 is of order exp(-2 pi^2
 * sigma^2) = 3e-6), while the unblurred pixel image's own centroid, which
 * the old order (blur after integration) kept, is off by up to ~0.002 px.
 * Curved edges, moments along both axes and corrections spilling across
 * tiles all take part. */
static void test_blur_keeps_light_and_centres_it(void **state)
{
    (void)state;
    char err[160];
    static const dc_emu_camera cam = {1280, 960, 1050.0, 1048.0, 652.3, 487.9, 0.0, {0.0}, 0};
    dc_renderer *r = emu_test_renderer(&cam);
    dc_emu_board bd;
    emu_test_board("dots:9x7:30:d8", &bd);
    size_t px = (size_t)cam.width * cam.height;
    uint8_t *img = malloc(px);
    float *sharp = malloc(sizeof(float) * px);
    assert_non_null(img);
    assert_non_null(sharp);
    double worst_light = 0.0, worst_c = 0.0, worst_sharp = 0.0;
    for (int view = 0; view < 3; view++) {
        double rv[3] = {0.45 - 0.3 * view, -0.35 + 0.25 * view, 0.2 + 0.1 * view};
        double tv[3] = {-120.0 + 7.3 * view, -90.0 + 3.1 * view, 420.0 + 40.0 * view};
        dc_emu_pose pose;
        dc_emu_pose_from_rvec(rv, tv, &pose);
        dc_render_params p = emu_test_clean_params(0.0);
        assert_int_equal(dc_render_board(r, &bd, &pose, &p, img, cam.width, err, sizeof err), 0);
        memcpy(sharp, dc_renderer_scene(r), sizeof(float) * px);
        p.blur_sigma = 0.8;
        assert_int_equal(dc_render_board(r, &bd, &pose, &p, img, cam.width, err, sizeof err), 0);
        const float *blurred = dc_renderer_scene(r);
        for (int32_t row = 0; row < 7; row += 2)
            for (int32_t col = 0; col < 9; col += 2) {
                dc_dot_truth d;
                dc_truth_dot(&cam, &bd, &pose, row, col, &d);
                int32_t half = (int32_t)(0.5 * d.major) + 6;
                int32_t i0 = (int32_t)d.u_contour - half, j0 = (int32_t)d.v_contour - half;
                assert_true(d.visible && i0 >= 0 && j0 >= 0 && i0 + 2 * half < cam.width &&
                            j0 + 2 * half < cam.height);
                double m[2][3] = {{0.0}};
                for (int32_t j = j0; j <= j0 + 2 * half; j++)
                    for (int32_t i = i0; i <= i0 + 2 * half; i++)
                        for (int k = 0; k < 2; k++) {
                            const float *img_k = k == 0 ? sharp : blurred;
                            double w = p.bright - img_k[(size_t)j * cam.width + i];
                            m[k][0] += w;
                            m[k][1] += w * i;
                            m[k][2] += w * j;
                        }
                worst_light = fmax(worst_light, fabs(m[1][0] / m[0][0] - 1.0));
                worst_c = fmax(worst_c, hypot(m[1][1] / m[1][0] - d.u_contour, m[1][2] / m[1][0] - d.v_contour));
                worst_sharp =
                    fmax(worst_sharp, hypot(m[0][1] / m[0][0] - d.u_contour, m[0][2] / m[0][0] - d.v_contour));
            }
    }
    printf("blur 0.8 on dots: light kept within %.2e, centroid within %.5f px of the ellipse centre "
           "(unblurred pixel image: %.5f px)\n",
           worst_light, worst_c, worst_sharp);
    assert_true(worst_light < 1e-5);
    assert_true(worst_c < 1e-4);
    free(sharp);
    free(img);
    dc_renderer_destroy(r);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_pixel_kernel_sums_to_one_is_symmetric_and_integrates_b),
    cmocka_unit_test(test_straight_edge_matches_continuous_blur),
    cmocka_unit_test(test_blur_keeps_light_and_centres_it))
