/* Fixed-point helpers against exact integer facts and against a
 * double-precision reference written here (series, no libm), never against
 * their own earlier output. */
#include "tests/c/test_util.h"

#include "common/fixed.h"

static uint64_t rng = 88172645463325252ull;
static uint64_t rnd64(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return rng;
}

static const double PI = 3.14159265358979323846;

static double ref_sqrt(double v)
{
    if (v <= 0)
        return 0;
    double x = v > 1 ? v : 1;
    for (int i = 0; i < 200; i++)
        x = 0.5 * (x + v / x);
    return x;
}

/* atan for |t| <= 1 by halving the argument twice and a Taylor series. */
static double ref_atan_unit(double t)
{
    for (int k = 0; k < 3; k++)
        t = t / (1 + ref_sqrt(1 + t * t));
    double sum = 0, p = t;
    for (int n = 0; n < 40; n++) {
        sum += (n % 2 ? -p : p) / (2 * n + 1);
        p *= t * t;
    }
    return 8 * sum;
}

static double ref_atan2_deg(double y, double x)
{
    if (x == 0 && y == 0)
        return 0;
    double ax = x < 0 ? -x : x, ay = y < 0 ? -y : y;
    double a = ax >= ay ? ref_atan_unit(ay / ax) : PI / 2 - ref_atan_unit(ax / ay);
    if (x < 0)
        a = PI - a;
    if (y < 0)
        a = -a;
    return a * 180 / PI;
}

static void ref_cos_sin(double deg, double *c, double *s)
{
    double a = deg * PI / 180;
    while (a > PI)
        a -= 2 * PI;
    while (a < -PI)
        a += 2 * PI;
    double term = 1, cs = 0, sn = 0;
    for (int n = 0; n < 40; n++) { /* term = a^n / n! */
        if (n % 4 == 0)
            cs += term;
        else if (n % 4 == 1)
            sn += term;
        else if (n % 4 == 2)
            cs -= term;
        else
            sn -= term;
        term *= a / (n + 1);
    }
    *c = cs;
    *s = sn;
}

static void test_isqrt_is_floor_sqrt(void **state)
{
    (void)state;
    const uint64_t edges[] = {0, 1, 2, 3, 4, 15, 16, 17, 0xFFFFFFFFull, 0x100000000ull, 0xFFFFFFFFFFFFFFFFull,
                              0xFFFFFFFE00000001ull, 0xFFFFFFFE00000000ull};
    for (size_t i = 0; i < sizeof edges / sizeof edges[0]; i++) {
        uint64_t v = edges[i], r = dc_isqrt64(v);
        assert_true(r * r <= v);
        assert_true(r == 0xFFFFFFFFull || (r + 1) * (r + 1) > v);
    }
    for (int i = 0; i < 100000; i++) {
        uint64_t v = rnd64() >> (rnd64() % 64);
        uint64_t r = dc_isqrt64(v);
        assert_true(r * r <= v);
        assert_true(r == 0xFFFFFFFFull || (r + 1) * (r + 1) > v);
        uint32_t v32 = (uint32_t)v;
        uint64_t r32 = dc_isqrt32(v32);
        assert_true(r32 * r32 <= v32 && (r32 + 1) * (r32 + 1) > v32);
    }
    assert_int_equal(dc_isqrt64(0xFFFFFFFFFFFFFFFFull), 0xFFFFFFFFu);
}

static void test_q16_arithmetic(void **state)
{
    (void)state;
    assert_int_equal(dc_q16_mul(3 * DC_Q16_ONE, DC_Q16_HALF), 3 * DC_Q16_HALF);
    assert_int_equal(dc_q16_mul(-3 * DC_Q16_ONE, DC_Q16_HALF), -3 * DC_Q16_HALF);
    assert_int_equal(dc_q16_div(DC_Q16_ONE, 3 * DC_Q16_ONE), 21845); /* 65536 / 3 = 21845.33 */
    assert_int_equal(dc_q16_div(2 * DC_Q16_ONE, 3 * DC_Q16_ONE), 43691); /* 43690.67 rounds up */
    assert_int_equal(dc_q16_div(-2 * DC_Q16_ONE, 3 * DC_Q16_ONE), -43691); /* symmetric */
    assert_int_equal(dc_q16_div(INT32_MAX, 1), INT32_MAX); /* saturates */
    assert_int_equal(dc_q16_div(INT32_MIN, 1), INT32_MIN);
    assert_int_equal(dc_q16_ratio(1, 0), INT32_MAX);
    assert_int_equal(dc_q16_ratio(-1, 0), INT32_MIN);
    assert_int_equal(dc_q16_ratio((int64_t)1 << 50, ((int64_t)1 << 50) / 3), 3 * DC_Q16_ONE);
    /* big numerators keep their fraction: 2^60 / (2^60 / 2.5) = 2.5 */
    assert_int_equal(dc_q16_ratio((int64_t)1 << 60, ((int64_t)1 << 61) / 5), 5 * DC_Q16_HALF);
    assert_int_equal(dc_q16_ratio(-((int64_t)1 << 60), ((int64_t)1 << 61) / 5), -5 * DC_Q16_HALF);
    assert_int_equal(dc_q16_ratio(INT64_MAX, 1), INT32_MAX); /* saturates, no overflow inside */
    assert_int_equal(dc_q16_ratio(INT64_MIN, 1), INT32_MIN);
    assert_int_equal(dc_q16_ratio(INT64_MIN, -1), INT32_MAX);
    assert_int_equal(dc_atan2_deg_q16(INT64_MIN, INT64_MIN), -135 * DC_Q16_ONE);
    assert_int_equal(dc_shr_round(3, 1), 2);
    assert_int_equal(dc_shr_round(-3, 1), -2);
    assert_int_equal(dc_shr_round(5, 0), 5);
    assert_int_equal(dc_q16_floor(-DC_Q16_HALF), -1);
    assert_int_equal(dc_q16_round(-DC_Q16_HALF), -1);
    assert_int_equal(dc_q16_round(DC_Q16_HALF - 1), 0);
    assert_int_equal(dc_q16_from_int(-5), -5 * DC_Q16_ONE);
    assert_int_equal(dc_sat32((int64_t)INT32_MAX + 5), INT32_MAX);
    assert_int_equal(dc_sat32((int64_t)INT32_MIN - 5), INT32_MIN);
    assert_int_equal(dc_clz64(0), 64);
    assert_int_equal(dc_clz64(1), 63);
    assert_int_equal(dc_clz64(0x8000000000000000ull), 0);
}

static void test_q16_sqrt(void **state)
{
    (void)state;
    assert_int_equal(dc_q16_sqrt(4 * DC_Q16_ONE), 2 * DC_Q16_ONE);
    assert_int_equal(dc_q16_sqrt(DC_Q16_ONE / 4), DC_Q16_HALF);
    assert_int_equal(dc_q16_sqrt(-5), 0);
    for (int i = 0; i < 20000; i++) {
        dc_q16 v = (dc_q16)(rnd64() & 0x7FFFFFFF);
        double want = ref_sqrt(v / 65536.0) * 65536.0;
        double got = dc_q16_sqrt(v);
        assert_true(got <= want + 1e-6 && got > want - 1.0); /* floor of the exact root */
    }
}

static void test_atan2_against_reference(void **state)
{
    (void)state;
    assert_int_equal(dc_atan2_deg_q16(0, 0), 0);
    double worst = 0;
    const int64_t special[][2] = {{1, 1}, {1, 0}, {0, -1}, {-1, -1}, {0, 1}, {-1, 0}, {1, -1000000000}};
    for (int i = 0; i < 7 + 50000; i++) {
        int64_t y, x;
        if (i < 7) {
            y = special[i][0];
            x = special[i][1];
        } else {
            int bits = 1 + (int)(rnd64() % 40);
            y = (int64_t)(rnd64() >> (64 - bits)) - ((int64_t)1 << (bits - 1));
            x = (int64_t)(rnd64() >> (64 - bits)) - ((int64_t)1 << (bits - 1));
            if (x == 0 && y == 0)
                continue;
        }
        double want = ref_atan2_deg((double)y, (double)x);
        double got = dc_atan2_deg_q16(y, x) / 65536.0;
        assert_true(got > -180.0 && got <= 180.0);
        double err = got - want;
        if (err > 180)
            err -= 360; /* +180 and -180 are the same direction */
        if (err < -180)
            err += 360;
        err = err < 0 ? -err : err;
        if (err > worst)
            worst = err;
    }
    print_message("atan2: worst error %.6f degree\n", worst);
    assert_true(worst < 0.001);
    assert_int_equal(dc_atan2_deg_q16(0, -5), 180 * DC_Q16_ONE); /* (-180, 180] */
}

static void test_cos_sin_against_reference(void **state)
{
    (void)state;
    double worst = 0;
    for (int i = 0; i < 20000; i++) {
        dc_q16 deg = (dc_q16)(rnd64() % (2000u << 16)) - (1000 << 16);
        dc_q30 c, s;
        dc_cos_sin_q30(deg, &c, &s);
        double rc, rs;
        ref_cos_sin(deg / 65536.0, &rc, &rs);
        double ec = c / 1073741824.0 - rc, es = s / 1073741824.0 - rs;
        ec = ec < 0 ? -ec : ec;
        es = es < 0 ? -es : es;
        if (ec > worst)
            worst = ec;
        if (es > worst)
            worst = es;
    }
    print_message("cos/sin: worst error %.3g\n", worst);
    assert_true(worst < 1e-7);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_isqrt_is_floor_sqrt),
    cmocka_unit_test(test_q16_arithmetic),
    cmocka_unit_test(test_q16_sqrt),
    cmocka_unit_test(test_atan2_against_reference),
    cmocka_unit_test(test_cos_sin_against_reference))
