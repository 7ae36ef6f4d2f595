/* The renderer's camera model: Rodrigues, distortion and its Jacobian,
 * Newton undistortion, the least-squares ellipse and the dot truth. */
#include "tests/c/test_util.h"

#include <math.h>

#include "firmware/hal/emu/render/camera_model.h"
#include "firmware/hal/emu/render/ellipse_fit.h"
#include "firmware/hal/emu/render/truth.h"

static const dc_emu_camera WIDE = {1280, 960, 1050.0, 1048.0, 652.3, 487.9, 0.0,
                                   {-0.30, 0.12, 0.0008, -0.0005, -0.025, 0.0, 0.0, 0.0}, 5};
static const dc_emu_camera RATIONAL = {1280, 960, 900.0, 905.0, 640.2, 479.1, 0.7,
                                       {0.4, -0.1, 0.001, 0.002, 0.02, 0.6, -0.05, 0.01}, 8};

static void test_rodrigues_quarter_turn(void **state)
{
    (void)state;
    double r[3] = {0.0, 0.0, 1.57079632679489662}, R[9];
    dc_emu_rodrigues(r, R);
    /* A quarter turn about Z takes X to Y. */
    assert_true(fabs(R[0]) < 1e-15 && fabs(R[3] - 1.0) < 1e-15 && fabs(R[6]) < 1e-15);
    assert_true(fabs(R[1] + 1.0) < 1e-15 && fabs(R[8] - 1.0) < 1e-15);
}

static void test_rodrigues_is_a_rotation(void **state)
{
    (void)state;
    double vecs[3][3] = {{0.3, -0.2, 0.9}, {1e-7, 2e-7, -1e-7}, {2.5, 1.0, -0.5}};
    for (int k = 0; k < 3; k++) {
        double R[9];
        dc_emu_rodrigues(vecs[k], R);
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) {
                double dot = 0.0;
                for (int i = 0; i < 3; i++)
                    dot += R[3 * i + a] * R[3 * i + b];
                assert_true(fabs(dot - (a == b ? 1.0 : 0.0)) < 1e-14);
            }
        /* The axis is fixed. */
        for (int i = 0; i < 3; i++) {
            double y = R[3 * i] * vecs[k][0] + R[3 * i + 1] * vecs[k][1] + R[3 * i + 2] * vecs[k][2];
            assert_true(fabs(y - vecs[k][i]) < 1e-14);
        }
    }
}

static void test_pinhole_projection(void **state)
{
    (void)state;
    dc_emu_camera cam = {640, 480, 800.0, 810.0, 320.5, 240.25, 0.0, {0}, 0};
    double p[3] = {10.0, -20.0, 400.0}, u, v;
    assert_int_equal(dc_emu_camera_project(&cam, p, &u, &v), 0);
    assert_true(fabs(u - (800.0 * 10.0 / 400.0 + 320.5)) < 1e-12);
    assert_true(fabs(v - (810.0 * -20.0 / 400.0 + 240.25)) < 1e-12);
    double behind[3] = {0.0, 0.0, -1.0};
    assert_int_equal(dc_emu_camera_project(&cam, behind, &u, &v), -1);
}

static void check_jacobian(const dc_emu_camera *cam)
{
    double pts[4][2] = {{0.1, -0.2}, {-0.5, 0.3}, {0.45, 0.35}, {0.0, 0.0}};
    for (int k = 0; k < 4; k++) {
        double x = pts[k][0], y = pts[k][1], jac[4], xd, yd;
        dc_emu_camera_distort(cam, x, y, &xd, &yd, jac);
        double h = 1e-6, a, b, c, d;
        dc_emu_camera_distort(cam, x + h, y, &a, &b, NULL);
        dc_emu_camera_distort(cam, x - h, y, &c, &d, NULL);
        assert_true(fabs((a - c) / (2 * h) - jac[0]) < 1e-7);
        assert_true(fabs((b - d) / (2 * h) - jac[2]) < 1e-7);
        dc_emu_camera_distort(cam, x, y + h, &a, &b, NULL);
        dc_emu_camera_distort(cam, x, y - h, &c, &d, NULL);
        assert_true(fabs((a - c) / (2 * h) - jac[1]) < 1e-7);
        assert_true(fabs((b - d) / (2 * h) - jac[3]) < 1e-7);
    }
}

static void test_distortion_jacobian_matches_differences(void **state)
{
    (void)state;
    check_jacobian(&WIDE);
    check_jacobian(&RATIONAL);
}

/* Undistorting every 7th pixel of the image and distorting back lands on
 * the pixel again. */
static void check_round_trip(const dc_emu_camera *cam)
{
    double worst = 0.0;
    for (int32_t v = -1; v <= cam->height; v += 7)
        for (int32_t u = -1; u <= cam->width; u += 7) {
            double x, y, xd, yd, pu, pv;
            assert_true(dc_emu_camera_undistort(cam, u, v, &x, &y) >= 0);
            dc_emu_camera_distort(cam, x, y, &xd, &yd, NULL);
            dc_emu_camera_to_pixel(cam, xd, yd, &pu, &pv);
            worst = fmax(worst, fmax(fabs(pu - u), fabs(pv - v)));
        }
    assert_true(worst < 1e-9);
}

static void test_undistort_round_trip(void **state)
{
    (void)state;
    check_round_trip(&WIDE);
    check_round_trip(&RATIONAL);
}

static void test_validate_rejects_bad_cameras(void **state)
{
    (void)state;
    char err[128];
    dc_emu_camera cam = WIDE;
    assert_int_equal(dc_emu_camera_validate(&cam, err, sizeof err), 0);
    cam.fx = -1.0;
    assert_int_equal(dc_emu_camera_validate(&cam, err, sizeof err), -1);
    cam = WIDE;
    cam.dist_count = 3;
    assert_int_equal(dc_emu_camera_validate(&cam, err, sizeof err), -1);
    cam = WIDE;
    cam.dist[6] = 0.1; /* past dist_count = 5 */
    assert_int_equal(dc_emu_camera_validate(&cam, err, sizeof err), -1);
    cam = WIDE;
    cam.width = 0;
    assert_int_equal(dc_emu_camera_validate(&cam, err, sizeof err), -1);
}

static void test_ellipse_fit_recovers_ellipse(void **state)
{
    (void)state;
    double u[360], v[360];
    double cu = 412.25, cv = -37.5, a = 40.0, b = 9.0, th = 1.1; /* semi-axes, radians */
    for (int i = 0; i < 360; i++) {
        double t = 6.283185307179586 * i / 360.0;
        u[i] = cu + a * cos(t) * cos(th) - b * sin(t) * sin(th);
        v[i] = cv + a * cos(t) * sin(th) + b * sin(t) * cos(th);
    }
    dc_emu_ellipse e;
    assert_int_equal(dc_emu_ellipse_fit(u, v, 360, &e), 0);
    assert_true(fabs(e.cu - cu) < 1e-9 && fabs(e.cv - cv) < 1e-9);
    assert_true(fabs(e.major - 2 * a) < 1e-9 && fabs(e.minor - 2 * b) < 1e-9);
    assert_true(fabs(e.angle_deg - th * 180.0 / 3.141592653589793) < 1e-8);
    /* Collinear points are no ellipse. */
    for (int i = 0; i < 360; i++)
        v[i] = 2.0 * u[i];
    assert_int_equal(dc_emu_ellipse_fit(u, v, 360, &e), -1);
}

static void test_truth_fronto_parallel(void **state)
{
    (void)state;
    dc_emu_camera cam = {800, 600, 1000.0, 1000.0, 399.5, 299.5, 0.0, {0}, 0};
    dc_target t;
    char err[DC_TARGET_ERR_MAX];
    assert_int_equal(dc_target_parse("dots:4x3:20:d10:marker", 22, &t, err, sizeof err), 0);
    dc_emu_board board;
    assert_int_equal(dc_emu_board_init(&board, &t), 0);
    /* Marker: 1.6 x 10 mm = 16 mm, under 0.9 x 20 mm = 18 mm. */
    assert_true(fabs(board.marker_radius_mm - 8.0) < 1e-12 && fabs(board.radius_mm - 5.0) < 1e-12);
    double r[3] = {0, 0, 0}, tv[3] = {-30.0, -20.0, 500.0};
    dc_emu_pose pose;
    dc_emu_pose_from_rvec(r, tv, &pose);
    dc_dot_truth out[12];
    assert_int_equal(dc_truth_board(&cam, &board, &pose, out, 12), 12);
    for (int i = 0; i < 12; i++) {
        double expect_u = 1000.0 * (out[i].x_mm - 30.0) / 500.0 + 399.5;
        assert_true(fabs(out[i].u_centre - expect_u) < 1e-9);
        assert_true(fabs(out[i].u_contour - out[i].u_centre) < 1e-9);
        assert_true(fabs(out[i].v_contour - out[i].v_centre) < 1e-9);
        double diameter = 2.0 * 1000.0 * out[i].radius_mm / 500.0;
        assert_true(fabs(out[i].major - diameter) < 1e-9 && fabs(out[i].minor - diameter) < 1e-9);
        assert_int_equal(out[i].visible, 1);
    }
    assert_true(fabs(out[0].major - 32.0) < 1e-9);
    /* Pushed half off the image: the left column is no longer visible. */
    tv[0] = -250.0;
    dc_emu_pose_from_rvec(r, tv, &pose);
    dc_truth_board(&cam, &board, &pose, out, 12);
    assert_int_equal(out[0].visible, 0);
    assert_int_equal(out[3].visible, 1);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_rodrigues_quarter_turn),
    cmocka_unit_test(test_rodrigues_is_a_rotation),
    cmocka_unit_test(test_pinhole_projection),
    cmocka_unit_test(test_distortion_jacobian_matches_differences),
    cmocka_unit_test(test_undistort_round_trip),
    cmocka_unit_test(test_validate_rejects_bad_cameras),
    cmocka_unit_test(test_ellipse_fit_recovers_ellipse),
    cmocka_unit_test(test_truth_fronto_parallel))
