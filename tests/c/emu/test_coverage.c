/* The coverage core: the sample positions inside a pixel against exact
 * Newton undistortion, and rendered coverage against brute force. */
#include "tests/c/test_util.h"

#include "tests/c/emu/render_fixture.h"

#include <math.h>

#include "firmware/hal/emu/render/render.h"
#include "firmware/hal/emu/render/truth.h"

static const dc_emu_camera WIDE = {1280, 960, 1050.0, 1048.0, 652.3, 487.9, 0.0,
                                   {-0.30, 0.12, 0.0008, -0.0005, -0.025, 0.0, 0.0, 0.0}, 5};

/* Board point seen at pixel (u, v), by Newton undistortion and a plane
 * intersection: the reference the renderer's interpolation must match. */
static int exact_board_point(const dc_emu_camera *cam, const dc_emu_pose *p, double u, double v, double *bx,
                             double *by)
{
    double x, y;
    if (dc_emu_camera_undistort(cam, u, v, &x, &y) < 0)
        return -1;
    /* Solve R (X, Y, 0) + t = s (x, y, 1) for X, Y, s. */
    const double *R = p->R;
    double m[3][3] = {{R[0], R[1], -x}, {R[3], R[4], -y}, {R[6], R[7], -1.0}};
    double rhs[3] = {-p->t[0], -p->t[1], -p->t[2]};
    double det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                 m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    double dx = rhs[0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (rhs[1] * m[2][2] - m[1][2] * rhs[2]) +
                m[0][2] * (rhs[1] * m[2][1] - m[1][1] * rhs[2]);
    double dy = m[0][0] * (rhs[1] * m[2][2] - m[1][2] * rhs[2]) - rhs[0] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                m[0][2] * (m[1][0] * rhs[2] - rhs[1] * m[2][0]);
    *bx = dx / det;
    *by = dy / det;
    return 0;
}

static dc_emu_pose tilted_pose(void)
{
    double r[3] = {0.45, -0.55, 0.2}, t[3] = {-150.0, -110.0, 420.0};
    dc_emu_pose p;
    dc_emu_pose_from_rvec(r, t, &p);
    return p;
}

/* The renderer maps sample points through cached corner rays, cubic
 * interpolation and a biquadratic patch; re-projecting its board points
 * exactly must land within 1e-4 px of the sample positions, even in the
 * corners of a strongly distorted image. */
static void test_sample_points_match_exact_mapping(void **state)
{
    (void)state;
    char err[160];
    dc_renderer *r = dc_renderer_create(&WIDE, err, sizeof err);
    assert_non_null(r);
    dc_emu_pose pose = tilted_pose();
    enum { SS = 8 };
    double xy[2 * SS * SS], worst = 0.0;
    int checked = 0;
    for (int32_t j = 0; j < WIDE.height; j += 37)
        for (int32_t i = 0; i < WIDE.width; i += 41) {
            int32_t pi = (i == 0 ? 0 : i), pj = (j == 0 ? 0 : j);
            if (dc_renderer_sample_points(r, &pose, pi, pj, SS, xy) != 0)
                continue;
            for (int b = 0; b < SS; b++)
                for (int a = 0; a < SS; a++) {
                    double us = pi - 0.5 + (a + 0.5) / SS, vs = pj - 0.5 + (b + 0.5) / SS, u, v;
                    assert_int_equal(dc_emu_camera_project_board(&WIDE, &pose, xy[2 * (b * SS + a)],
                                                                 xy[2 * (b * SS + a) + 1], &u, &v),
                                     0);
                    worst = fmax(worst, hypot(u - us, v - vs));
                }
            checked++;
        }
    /* The last column and row, where the interpolation uses the extra ring. */
    assert_int_equal(dc_renderer_sample_points(r, &pose, WIDE.width - 1, WIDE.height - 1, SS, xy), 0);
    double bx, by, u, v;
    assert_int_equal(exact_board_point(&WIDE, &pose, WIDE.width - 1 - 0.5 + 0.5 / SS, WIDE.height - 1 - 0.5 + 0.5 / SS,
                                       &bx, &by),
                     0);
    dc_emu_camera_project_board(&WIDE, &pose, xy[0], xy[1], &u, &v);
    worst = fmax(worst, hypot(u - (WIDE.width - 1.5 + 0.5 / SS), v - (WIDE.height - 1.5 + 0.5 / SS)));
    assert_true(hypot(bx - xy[0], by - xy[1]) < 1e-4);
    printf("sample mapping: %d pixels, worst error %.3g px\n", checked, worst);
    assert_true(checked > 600);
    assert_true(worst < 1e-4);
    dc_renderer_destroy(r);
}

/* Brute-force coverage of pixel (i, j): n x n point samples, each mapped
 * by exact undistortion; value 1 in a dot, 0 on the board, -1 off it. */
static double brute_coverage(const dc_emu_board *bd, const dc_emu_pose *pose, int32_t i, int32_t j, int n)
{
    double sum = 0.0;
    for (int b = 0; b < n; b++)
        for (int a = 0; a < n; a++) {
            double x, y;
            if (exact_board_point(&WIDE, pose, i - 0.5 + (a + 0.5) / n, j - 0.5 + (b + 0.5) / n, &x, &y) != 0)
                continue;
            if (x < bd->x_min || x > bd->x_max || y < bd->y_min || y > bd->y_max) {
                sum -= 1.0;
                continue;
            }
            int32_t row = (int32_t)floor(y / bd->pitch_mm + 0.5), col = (int32_t)floor(x / bd->pitch_mm + 0.5);
            if (row < 0 || col < 0 || row >= bd->target.rows || col >= bd->target.cols)
                continue;
            double cx, cy, rad = dc_emu_board_dot_radius(bd, row, col);
            dc_emu_board_dot_centre(bd, row, col, &cx, &cy);
            if ((x - cx) * (x - cx) + (y - cy) * (y - cy) < rad * rad)
                sum += 1.0;
        }
    return sum / (n * n);
}

/* Rendered radiance (no blur, light or noise) against brute force in a
 * window: any pixel the conservative tests wrongly call "pure" would be off
 * by a large fraction of the contrast. */
static void check_window(dc_renderer *r, const dc_emu_board *bd, const dc_emu_pose *pose, int32_t i0, int32_t j0,
                         int32_t size, double *worst, double *mean)
{
    const float *scene = dc_renderer_scene(r);
    double sum = 0.0;
    for (int32_t j = j0; j < j0 + size; j++)
        for (int32_t i = i0; i < i0 + size; i++) {
            /* radiance levels: dot 0, board 100, background 200 -> 1, 0, -1 */
            double got = (100.0 - scene[(size_t)j * WIDE.width + i]) / 100.0;
            double d = fabs(got - brute_coverage(bd, pose, i, j, 20));
            *worst = fmax(*worst, d);
            sum += d;
        }
    *mean = sum / (size * size);
}

static void test_coverage_matches_brute_force(void **state)
{
    (void)state;
    char err[160];
    dc_renderer *r = emu_test_renderer(&WIDE);
    dc_emu_board bd;
    emu_test_board("dots:9x7:30:d16:marker", &bd);
    dc_emu_pose pose = tilted_pose();
    dc_render_params p = emu_test_clean_params(0.0);
    p.dark = 0.0;
    p.bright = 100.0;
    p.background = 200.0;
    uint8_t *img = malloc((size_t)WIDE.width * WIDE.height);
    assert_non_null(img);
    assert_int_equal(dc_render_board(r, &bd, &pose, &p, img, WIDE.width, err, sizeof err), 0);
    assert_true(dc_renderer_supersampled(r) > 1000);

    /* Windows on the edges of the marker dot and of a far corner dot, and
     * on a board corner. */
    dc_dot_truth marker, far;
    dc_truth_dot(&WIDE, &bd, &pose, 0, 0, &marker);
    dc_truth_dot(&WIDE, &bd, &pose, 6, 8, &far);
    double u, v;
    dc_emu_camera_project_board(&WIDE, &pose, bd.x_max, bd.y_max, &u, &v);
    double centres[3][2] = {
        {marker.u_contour + marker.minor / 2, marker.v_contour}, {far.u_contour, far.v_contour - far.minor / 2}, {u, v}};
    /* Edges get exact cell areas, so what remains is mostly the 20x20
     * reference's own point-sampling error (up to 1/40 on an edge). */
    const double worst_allowed[3] = {0.03, 0.03, 0.03};
    for (int k = 0; k < 3; k++) {
        double worst = 0.0, mean = 0.0;
        int32_t size = 30;
        check_window(r, &bd, &pose, (int32_t)centres[k][0] - size / 2, (int32_t)centres[k][1] - size / 2, size,
                     &worst, &mean);
        printf("coverage vs brute force (20x20 samples), window %d: worst %.4f, mean %.5f of the contrast\n", k,
               worst, mean);
        assert_true(worst < worst_allowed[k]);
        assert_true(mean < 0.003);
    }
    free(img);
    dc_renderer_destroy(r);
}

static void test_bad_parameters_are_refused(void **state)
{
    (void)state;
    char err[160];
    dc_render_params p;
    dc_render_params_default(&p);
    assert_int_equal(dc_render_params_validate(&p, err, sizeof err), 0);
    p.supersample = 0;
    assert_int_equal(dc_render_params_validate(&p, err, sizeof err), -1);
    dc_render_params_default(&p);
    p.light = 1.5;
    assert_int_equal(dc_render_params_validate(&p, err, sizeof err), -1);
    dc_render_params_default(&p);
    p.noise_sigma = NAN;
    assert_int_equal(dc_render_params_validate(&p, err, sizeof err), -1);
    /* A distortion that folds over inside the image cannot be rendered. */
    dc_emu_camera folded = WIDE;
    folded.dist[0] = -1.5;
    folded.dist[1] = 0.0;
    folded.dist[4] = 0.0;
    assert_null(dc_renderer_create(&folded, err, sizeof err));
}

DC_TEST_MAIN(
    cmocka_unit_test(test_sample_points_match_exact_mapping),
    cmocka_unit_test(test_coverage_matches_brute_force),
    cmocka_unit_test(test_bad_parameters_are_refused))
