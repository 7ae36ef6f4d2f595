/* Measure mode's integer back-projection against a double-precision
 * projection of known plane points (pinhole camera, zero table, tilted
 * plane), and the circle-centre construction for a tilted dot. */
#include "tests/c/test_util.h"

#include <math.h>

#define PI 3.14159265358979323846

#include "common/bytes.h"
#include "common/calib.h"
#include "firmware/app/measure.h"

#define W 1600
#define H 1200
#define STEP 64
#define NX 26 /* (NX - 1) * STEP >= W - 1 */
#define NY 20

static uint8_t table[8 * NX * NY]; /* all offsets zero: an ideal lens */
static uint8_t rec[DC_CALIB_MAX_SIZE];

static const double FX = 1500.0, FY = 1490.0, CX = 801.5, CY = 598.25;
static double R[9], T[3] = {-40.0, 25.0, 520.0};

static void rotation(double ax, double ay, double az, double *m)
{
    double cx = cos(ax), sx = sin(ax), cy = cos(ay), sy = sin(ay), cz = cos(az), sz = sin(az);
    double rx[9] = {1, 0, 0, 0, cx, -sx, 0, sx, cx};
    double ry[9] = {cy, 0, sy, 0, 1, 0, -sy, 0, cy};
    double rz[9] = {cz, -sz, 0, sz, cz, 0, 0, 0, 1};
    double t[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            t[3 * i + j] = 0;
            for (int k = 0; k < 3; k++)
                t[3 * i + j] += ry[3 * i + k] * rx[3 * k + j];
        }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            m[3 * i + j] = 0;
            for (int k = 0; k < 3; k++)
                m[3 * i + j] += rz[3 * i + k] * t[3 * k + j];
        }
}

static void project(double X, double Y, double *u, double *v)
{
    double p[3];
    for (int i = 0; i < 3; i++)
        p[i] = R[3 * i] * X + R[3 * i + 1] * Y + T[i];
    *u = FX * p[0] / p[2] + CX;
    *v = FY * p[1] / p[2] + CY;
}

static void make_calib(dc_calib *c, double tilt_x)
{
    memset(c, 0, sizeof *c);
    rotation(tilt_x, tilt_x == 0.35 ? -0.25 : 0, tilt_x == 0.35 ? 0.4 : 0, R);
    c->sequence = 1;
    strcpy(c->serial, "M-1");
    c->width = W;
    c->height = H;
    c->model = DC_CALIB_MODEL_OPENCV5;
    c->fx = (int64_t)llround(FX * 4294967296.0);
    c->fy = (int64_t)llround(FY * 4294967296.0);
    c->cx = (int64_t)llround(CX * 4294967296.0);
    c->cy = (int64_t)llround(CY * 4294967296.0);
    c->has_pose = 1;
    for (int k = 0; k < 9; k++)
        c->rotation[k] = (dc_q30)lround(R[k] * 1073741824.0);
    for (int k = 0; k < 3; k++)
        c->translation_mm[k] = (int64_t)llround(T[k] * 4294967296.0);
    c->has_table = 1;
    c->table_step_px = STEP;
    c->table_nodes_x = NX;
    c->table_nodes_y = NY;
    c->table_data = table;
    size_t n = 0;
    assert_int_equal(dc_calib_encode(c, rec, sizeof rec, &n), DC_CALIB_OK);
    assert_int_equal(dc_calib_decode(rec, n, c), DC_CALIB_OK); /* as the camera holds it */
    assert_true(dc_measure_ready(c));
}

static dc_q16 q16(double v) { return (dc_q16)lround(v * 65536.0); }

static void test_points_back_project(void **state)
{
    (void)state;
    dc_calib c;
    make_calib(&c, 0.35);
    double worst = 0;
    for (double X = -60; X <= 140; X += 20)
        for (double Y = -50; Y <= 100; Y += 25) {
            double u, v;
            project(X, Y, &u, &v);
            if (u < 0 || v < 0 || u > W - 1 || v > H - 1)
                continue;
            int64_t x, y;
            assert_int_equal(dc_measure_point(&c, q16(u), q16(v), &x, &y), 0);
            double e = hypot(x / 65536.0 - X, y / 65536.0 - Y);
            worst = e > worst ? e : worst;
        }
    /* Budget: Q16 steps of the pixel (7.6e-6 px, up to 1e-5 mm on this
     * tilted plane) and of t and the working depth (7.6e-6 mm each). */
    assert_true(worst < 5e-5);
}

static void test_dot_centre_is_the_circle_centre(void **state)
{
    (void)state;
    dc_calib c;
    make_calib(&c, 0.35);
    /* The image of a 12 mm dot: sample its rim, fit nothing, build the
     * ellipse from the rim's image exactly (centre, axes, angle). */
    const double X0 = 30, Y0 = 20, rad = 6;
    double su = 0, sv = 0, pts[360][2];
    for (int k = 0; k < 360; k++) {
        double a = k * PI / 180;
        project(X0 + rad * cos(a), Y0 + rad * sin(a), &pts[k][0], &pts[k][1]);
    }
    /* Conic through the rim image by its moments: for points on an ellipse
     * sampled uniformly in the preimage angle, use the 2x2 covariance of
     * the projective image for axes and angle, and the centre of the conic
     * from five points (here: a direct least-squares fit in double). */
    double m[5][6] = {{0}};
    for (int k = 0; k < 360; k++) {
        double x = pts[k][0], y = pts[k][1];
        double row[6] = {x * x, x * y, y * y, x, y, 1};
        for (int i = 0; i < 5; i++)
            for (int j = 0; j < 6; j++)
                m[i][j] += row[i] * row[j];
        su += x;
        sv += y;
    }
    /* Solve A c = -f (f = 1) by Gaussian elimination on the 5x5 normal equations. */
    double a[5][6];
    for (int i = 0; i < 5; i++) {
        for (int j = 0; j < 5; j++)
            a[i][j] = m[i][j];
        a[i][5] = -m[i][5];
    }
    for (int p = 0; p < 5; p++)
        for (int i = p + 1; i < 5; i++) {
            double f = a[i][p] / a[p][p];
            for (int j = p; j < 6; j++)
                a[i][j] -= f * a[p][j];
        }
    double s[5];
    for (int i = 4; i >= 0; i--) {
        s[i] = a[i][5];
        for (int j = i + 1; j < 5; j++)
            s[i] -= a[i][j] * s[j];
        s[i] /= a[i][i];
    }
    double A = s[0], B = s[1], C = s[2], D = s[3], E = s[4], F = 1;
    double den = 4 * A * C - B * B;
    double uc = (B * E - 2 * C * D) / den, vc = (B * D - 2 * A * E) / den;
    double theta = 0.5 * atan2(B, A - C);
    double k0 = A * uc * uc + B * uc * vc + C * vc * vc - F;
    double l1 = A * cos(theta) * cos(theta) + B * cos(theta) * sin(theta) + C * sin(theta) * sin(theta);
    double l2 = A * sin(theta) * sin(theta) - B * cos(theta) * sin(theta) + C * cos(theta) * cos(theta);
    double ax1 = sqrt(k0 / l1), ax2 = sqrt(k0 / l2);
    double major = ax1 > ax2 ? ax1 : ax2, minor = ax1 > ax2 ? ax2 : ax1;
    double ang = (ax1 > ax2 ? theta : theta + PI / 2) * 180 / PI;
    while (ang < 0)
        ang += 180;
    while (ang >= 180)
        ang -= 180;
    dc_blob e;
    memset(&e, 0, sizeof e);
    e.u = q16(uc);
    e.v = q16(vc);
    e.major = q16(2 * major);
    e.minor = q16(2 * minor);
    e.angle_deg = q16(ang);
    dc_q16 x, y, r;
    assert_int_equal(dc_measure_dot(&c, &e, &x, &y, &r), 0);
    /* The ellipse centre's own back-projection is off by the perspective
     * bias; the chord construction removes it. */
    int64_t bx, by;
    assert_int_equal(dc_measure_point(&c, e.u, e.v, &bx, &by), 0);
    double bias = hypot(bx / 65536.0 - X0, by / 65536.0 - Y0);
    double err = hypot(x / 65536.0 - X0, y / 65536.0 - Y0);
    assert_true(bias > 1e-3);
    assert_true(err < 1e-4);
    assert_true(fabs(r / 65536.0 - rad) < 1e-3);
    (void)su;
    (void)sv;
}

static void test_refusals(void **state)
{
    (void)state;
    dc_calib c;
    int64_t x, y;
    /* A plane seen almost edge-on: rays below its horizon meet it behind
     * the camera, rays above it in front. */
    make_calib(&c, 1.45);
    assert_int_equal(dc_measure_point(&c, q16(800), q16(1100), &x, &y), -1);
    assert_int_equal(dc_measure_point(&c, q16(800), q16(100), &x, &y), 0);
    dc_calib none;
    memset(&none, 0, sizeof none);
    dc_blob e;
    memset(&e, 0, sizeof e);
    dc_q16 a, b, r;
    assert_false(dc_measure_ready(&none));
    assert_int_equal(dc_measure_dot(&none, &e, &a, &b, &r), -1);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_points_back_project),
    cmocka_unit_test(test_dot_centre_is_the_circle_centre),
    cmocka_unit_test(test_refusals))
