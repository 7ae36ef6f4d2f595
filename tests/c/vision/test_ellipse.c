/* Ellipse fit: exact recovery on ideal points at every scale the detector
 * meets, robustness to noise, rejection of degenerate input, the solver. */
#include "tests/c/test_util.h"

#include "firmware/vision/ellipse.h"
#include "tests/c/vision/blobs_synth.h"

#define MAX_PTS 20000
static dc_edge_point pts[MAX_PTS];

static dc_q16 q16(double v) { return (dc_q16)(v * 65536.0 + (v >= 0 ? 0.5 : -0.5)); }
static double dbl(dc_q16 v) { return v / 65536.0; }

/* n points on the ellipse, at parameter angles from phase on, with optional noise along the normal. */
static void make_points(int n, double cx, double cy, double a, double b, double theta, double noise, uint64_t seed)
{
    syn_rng rng = {seed};
    double c = syn_cos(theta), s = syn_sin(theta);
    for (int i = 0; i < n; i++) {
        double t = 2 * SYN_PI * (i + 0.37) / n;
        double u = a * syn_cos(t), v = b * syn_sin(t);
        double nu = b * syn_cos(t), nv = a * syn_sin(t), nl = syn_sqrt(nu * nu + nv * nv);
        double e = noise * syn_gauss(&rng);
        u += e * nu / nl;
        v += e * nv / nl;
        pts[i].x = q16(cx + u * c - v * s);
        pts[i].y = q16(cy + u * s + v * c);
        pts[i].gx = pts[i].gy = 0;
        pts[i].mag2 = 1;
    }
}

static void exact_points_give_the_ellipse_back(void **state)
{
    (void)state;
    static const double cases[][6] = {
        /* cx, cy, a, b, theta(deg), n */
        {100.25, 80.75, 20, 12, 30, 150},     {13.1, 17.9, 4, 3.6, 100, 26},
        {2000.5, 1500.25, 150, 90, 170, 900}, {4095.9, 3071.1, 1400, 1300, 45, 8000},
        {640.3, 480.7, 40, 8, 89, 300},       {320.0, 240.0, 10, 10, 0, 60},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        const double *c = cases[k];
        make_points((int)c[5], c[0], c[1], c[2], c[3], c[4] * SYN_PI / 180, 0, 1);
        dc_ellipse e;
        assert_int_equal(dc_ellipse_fit(pts, (uint32_t)c[5], &e), 0);
        double tol = 1e-3 * (c[2] > 100 ? c[2] / 100 : 1); /* Q16 input rounding grows with size */
        assert_true(syn_abs(dbl(e.cx) - c[0]) < tol);
        assert_true(syn_abs(dbl(e.cy) - c[1]) < tol);
        assert_true(syn_abs(dbl(e.major) - 2 * c[2]) < 2 * tol);
        assert_true(syn_abs(dbl(e.minor) - 2 * c[3]) < 2 * tol);
        if (c[2] != c[3])
            assert_true(syn_angle_error(dbl(e.angle_deg), c[4]) < 0.05);
        assert_true(e.angle_deg >= 0 && e.angle_deg < 180 * 65536);
        assert_true(dbl(e.residual) < 0.002);
        assert_int_equal(e.used, (uint32_t)c[5]);
    }
}

static void noisy_points_keep_the_centre_within_the_noise_average(void **state)
{
    (void)state;
    /* 0.05 px of edge noise on 200 points: centre error ~ 0.05 sqrt(2 / 200) = 0.005 px
     * per axis. Over 50 batches of these 20 trials (other noise seeds) the worst trial
     * reached 0.0203 px, above the former bound of 0.02; 0.03 px is 6 sd (a 2-D
     * distance beyond it has probability exp(-18) per trial). The mean residual
     * ranged 0.048-0.051 px. */
    double worst = 0, sum_res = 0;
    for (int trial = 0; trial < 20; trial++) {
        make_points(200, 300.3 + trial, 200.6, 30, 21, trial * 0.3, 0.05, 100 + trial);
        dc_ellipse e;
        assert_int_equal(dc_ellipse_fit(pts, 200, &e), 0);
        double dx = dbl(e.cx) - (300.3 + trial), dy = dbl(e.cy) - 200.6;
        double d = syn_sqrt(dx * dx + dy * dy);
        worst = d > worst ? d : worst;
        sum_res += dbl(e.residual);
    }
    assert_true(worst < 0.03);
    double mean_res = sum_res / 20;
    assert_true(mean_res > 0.04 && mean_res < 0.06); /* the residual measures the noise */
}

static void many_points_are_subsampled(void **state)
{
    (void)state;
    make_points(MAX_PTS, 500.5, 400.5, 300, 200, 0.7, 0, 3);
    dc_ellipse e;
    assert_int_equal(dc_ellipse_fit(pts, MAX_PTS, &e), 0);
    assert_true(e.used <= DC_ELLIPSE_MAX_POINTS && e.used > DC_ELLIPSE_MAX_POINTS / 2);
    assert_true(syn_abs(dbl(e.cx) - 500.5) < 0.005 && syn_abs(dbl(e.cy) - 400.5) < 0.005);
}

static void degenerate_input_is_rejected(void **state)
{
    (void)state;
    dc_ellipse e;
    make_points(5, 10, 10, 5, 4, 0, 0, 1);
    assert_int_equal(dc_ellipse_fit(pts, 5, &e), -1);
    for (int i = 0; i < 50; i++) { /* a straight line */
        pts[i].x = q16(10 + i * 0.7);
        pts[i].y = q16(20 + i * 0.3);
    }
    assert_int_equal(dc_ellipse_fit(pts, 50, &e), -1);
    for (int i = 0; i < 50; i++) /* one point, repeated */
        pts[i].x = pts[i].y = q16(7.5);
    assert_int_equal(dc_ellipse_fit(pts, 50, &e), -1);
    for (int i = 0; i < 60; i++) { /* both branches of the hyperbola x^2 - y^2 = 25 */
        double t = -1.5 + 3.0 * (i % 30) / 29;
        double ch = (syn_exp(t) + syn_exp(-t)) / 2, sh = (syn_exp(t) - syn_exp(-t)) / 2;
        pts[i].x = q16(100 + (i < 30 ? 5 : -5) * ch);
        pts[i].y = q16(100 + 5 * sh);
    }
    assert_int_equal(dc_ellipse_fit(pts, 60, &e), -1);
    /* A steep hyperbola, 8 x^2 - 6 y^2 = 8 (so A - 1 = 7 under the trace
     * constraint): its conic terms near the int64 limit must not overflow. */
    for (int i = 0; i < 160; i++) {
        double t = -1.0 + 2.0 * (i % 40) / 39;
        double ch = (syn_exp(t) + syn_exp(-t)) / 2, sh = (syn_exp(t) - syn_exp(-t)) / 2;
        pts[i].x = q16(500 + ((i / 40) & 1 ? -100 : 100) * ch / syn_sqrt(8));
        pts[i].y = q16(400 + ((i / 40) & 2 ? -100 : 100) * sh / syn_sqrt(6));
    }
    assert_int_equal(dc_ellipse_fit(pts, 160, &e), -1);
}

static void solver_handles_pivoting_and_singularity(void **state)
{
    (void)state;
    /* x = (1, -2, 0.5), with a zero first pivot so rows must be swapped. The
     * system is scaled by 2 (integers) and by a large factor (scale-free). */
    const int64_t a0[9] = {0, 2, 4, 1, 1, 1, 3, 0, -2}, twice_x[3] = {2, -4, 1};
    int64_t a2[9], b2[3];
    for (int i = 0; i < 3; i++) {
        b2[i] = 0;
        for (int j = 0; j < 3; j++) {
            a2[i * 3 + j] = 2 * a0[i * 3 + j] * 1000003;
            b2[i] += a0[i * 3 + j] * twice_x[j] * 1000003;
        }
    }
    int64_t x[3];
    assert_int_equal(dc_ellipse_solve(a2, b2, 3, x), 0);
    assert_true(x[0] > (1 << 28) - 4 && x[0] < (1 << 28) + 4);
    assert_true(x[1] > -(2 << 28) - 4 && x[1] < -(2 << 28) + 4);
    assert_true(x[2] > (1 << 27) - 4 && x[2] < (1 << 27) + 4);
    int64_t sing[4] = {1, 2, 2, 4}, rhs[2] = {1, 2};
    assert_int_equal(dc_ellipse_solve(sing, rhs, 2, x), -1);
    int64_t big[1] = {1}, big_rhs[1] = {100}; /* |x| = 100 > 8 */
    assert_int_equal(dc_ellipse_solve(big, big_rhs, 1, x), -1);
    assert_int_equal(dc_ellipse_solve(big, big_rhs, 7, x), -1);
}

DC_TEST_MAIN(
    cmocka_unit_test(exact_points_give_the_ellipse_back),
    cmocka_unit_test(noisy_points_keep_the_centre_within_the_noise_average),
    cmocka_unit_test(many_points_are_subsampled),
    cmocka_unit_test(degenerate_input_is_rejected),
    cmocka_unit_test(solver_handles_pivoting_and_singularity))
