/* Subpixel edges: the log table, the parabola vertex, and edge positions on
 * rendered straight edges at known subpixel offsets. */
#include "tests/c/test_util.h"

#include "firmware/vision/canny.h"
#include "firmware/vision/subpixel.h"
#include "tests/c/vision/blobs_synth.h"

/* Test-side reference: log2 v = e + ln(m) / ln 2 with m in [1, 2), and
 * ln m = 2 atanh((m - 1) / (m + 1)) by its series. */
static double reference_log2(double v)
{
    int e = 0;
    while (v >= 2) {
        v /= 2;
        e++;
    }
    double z = (v - 1) / (v + 1), term = z, sum = 0;
    for (int k = 1; k < 60; k += 2) {
        sum += term / k;
        term *= z * z;
    }
    return e + 2 * sum / 0.69314718055994530942;
}

static void log2_matches_reference_within_a_q16_step(void **state)
{
    (void)state;
    assert_int_equal(dc_subpixel_log2_q16(0), 0);
    assert_int_equal(dc_subpixel_log2_q16(1), 0);
    assert_int_equal(dc_subpixel_log2_q16(2), 65536);
    assert_int_equal(dc_subpixel_log2_q16(1ull << 31), 31 * 65536);
    assert_int_equal(dc_subpixel_log2_q16(1ull << 45), 45 * 65536);
    uint64_t v = 3;
    int32_t previous = -1;
    for (int i = 0; i < 3000 && v < (1ull << 46); i++) {
        double want = reference_log2((double)v) * 65536.0;
        int32_t got = dc_subpixel_log2_q16(v);
        assert_true(syn_abs(got - want) <= 1.5);
        assert_true(got > previous);
        previous = got;
        v += 1 + v / 97; /* sweeps the range up to 2^46 */
    }
}

static void vertex_of_a_gaussian_is_exact(void **state)
{
    (void)state;
    assert_int_equal(dc_subpixel_offset(1000, 2000, 1000), 0);
    assert_int_equal(dc_subpixel_offset(1000, 2000, 4000), 0);   /* log-linear: no vertex */
    assert_int_equal(dc_subpixel_offset(3000, 2000, 1000), -65536); /* vertex beyond -1: clamped */
    assert_int_equal(dc_subpixel_offset(0, 2000, 1000), 0);
    /* A maximum half-way to the next sample. */
    assert_true(syn_abs(dc_subpixel_offset(1000, 4000, 4000) / 65536.0 - 0.5) < 1e-4);
    for (double t0 = -0.96; t0 < 0.97; t0 += 0.04) {
        for (double sigma = 0.9; sigma < 3.0; sigma += 0.5) {
            uint64_t m[3];
            for (int k = 0; k < 3; k++) {
                double d = (k - 1) - t0;
                double mag = 3e6 * syn_exp(-d * d / (2 * sigma * sigma)); /* 9-tap kernel scale */
                m[k] = (uint64_t)(mag * mag + 0.5);
            }
            double got = dc_subpixel_offset(m[0], m[1], m[2]) / 65536.0;
            assert_true(syn_abs(got - t0) < 2e-4);
            /* log2 |g|^2 of a Gaussian bends by -2 / (sigma^2 ln 2) per step^2 */
            double bend = dc_subpixel_bend(m[0], m[1], m[2]) / 65536.0;
            assert_true(syn_abs(bend + 2 / (sigma * sigma * 0.69314718)) < 1e-3);
        }
    }
}

/* erf by its Taylor series below 2.5 and the continued fraction of erfc above,
 * to ~1e-12 (the vision tests link without libm). */
static double test_erf(double x)
{
    double sign = x < 0 ? -1 : 1;
    x = syn_abs(x);
    if (x > 6)
        return sign;
    if (x < 2.5) {
        double term = x, sum = x;
        for (int n = 1; n < 80; n++) {
            term *= -x * x / n;
            sum += term / (2 * n + 1);
        }
        return sign * sum * 1.1283791670955126; /* 2 / sqrt(pi) */
    }
    double f = 0;
    for (int n = 60; n >= 1; n--)
        f = n / 2.0 / (x + f);
    return sign * (1 - syn_exp(-x * x) / (x + f) / 1.7724538509055160); /* sqrt(pi) */
}

/* A straight edge through (x0, y0) with unit normal (cos angle, sin angle): dark (40)
 * behind it, light (220) ahead, blurred by a Gaussian of blur px and integrated over
 * each pixel's area (a 12 x 12 midpoint rule on the smooth blurred step, good to
 * ~2e-4 px of edge position), then noise of sigma noise grey levels. syn_render's
 * point samples are not used here: they line up along (5, -7) and alias an edge of
 * that direction by up to 0.05 px, several times the detector's own error. */
static void render_straight_edge(uint8_t *px, int w, int h, double x0, double y0, double angle, double blur,
                                 double noise, uint64_t seed)
{
    enum { Q = 12 };
    double nx = syn_cos(angle), ny = syn_sin(angle);
    syn_rng rng = {seed * 2654435761u + 1};
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double d = (x - x0) * nx + (y - y0) * ny, cover = 0;
            if (d > 6 * blur + 1) {
                cover = 1;
            } else if (d > -6 * blur - 1) {
                for (int i = 0; i < Q; i++)
                    for (int j = 0; j < Q; j++) {
                        double sx = x - 0.5 + (i + 0.5) / Q, sy = y - 0.5 + (j + 0.5) / Q;
                        double ds = (sx - x0) * nx + (sy - y0) * ny;
                        cover += 0.5 * (1 + test_erf(ds / (blur * 1.4142135623730951)));
                    }
                cover /= Q * Q;
            }
            double v = syn_floor(40 + 180 * cover + noise * syn_gauss(&rng) + 0.5);
            px[y * w + x] = (uint8_t)(v < 0 ? 0 : (v > 255 ? 255 : v));
        }
}

typedef struct {
    double worst, rms; /* distance of the edge points from the true line, px */
    int count;
} line_error;

/* Canny and dc_subpixel_edge on a rendered straight edge (blur 1 px); every edge
 * pixel's point is compared with the true line. */
static line_error edge_line_error(double x0, double y0, double angle, double noise, uint64_t seed,
                                  dc_subpixel_scale scale)
{
    enum { W = 64, H = 64 };
    static uint8_t px[W * H], edges[W * H], active[2 * H];
    static uint8_t arena_buf[1 << 16];
    render_straight_edge(px, W, H, x0, y0, angle, 1.0, noise, seed);
    double nx = syn_cos(angle), ny = syn_sin(angle);
    dc_image img;
    dc_image_init(&img, W, H, W, px);
    dc_arena arena;
    dc_arena_init(&arena, arena_buf, sizeof arena_buf);
    dc_canny_thresholds th;
    dc_canny_thresholds_estimate(&img, &arena, &th);
    dc_canny_edges(&img, &th, &arena, edges, active);
    line_error out = {0, 0, 0};
    double sum2 = 0;
    for (int y = 8; y < H - 8; y++)
        for (int x = 8; x < W - 8; x++) {
            uint8_t v = edges[y * W + x];
            if (!v)
                continue;
            dc_edge_point p;
            uint32_t dir = (v & DC_EDGE_DIR_MASK) >> DC_EDGE_DIR_SHIFT;
            dc_subpixel_edge(&img, x, y, dir, scale, &p);
            double d = (p.x / 65536.0 - x0) * nx + (p.y / 65536.0 - y0) * ny;
            out.worst = syn_abs(d) > out.worst ? syn_abs(d) : out.worst;
            sum2 += d * d;
            out.count++;
            /* the gradient points from dark to light, along the normal */
            assert_true(p.gx * nx + p.gy * ny > 0);
            assert_int_equal(p.mag2, (uint32_t)(p.gx * p.gx + p.gy * p.gy));
            /* the point moved along the bucket's step only, by at most one step */
            int32_t sx, sy;
            dc_canny_step(dir, &sx, &sy);
            int64_t mx = p.x - (int64_t)x * 65536, my = p.y - (int64_t)y * 65536;
            assert_true(mx * sy == my * sx);
            int64_t reach = scale == DC_SUBPIXEL_FAR ? 2 * 65536 : 65536;
            assert_true(mx <= reach && mx >= -reach && my <= reach && my >= -reach);
            assert_true(p.bend < 0);
        }
    out.rms = out.count ? syn_sqrt(sum2 / out.count) : 0;
    return out;
}

/* Bounds per scale (narrow, wide, far), px, with what they were set from:
 * - noise-free, every fifth of 120 lines of all directions and offsets (k below): over
 *   the 120 the worst point was 0.0084, 0.0060, 0.0078 px; bound 0.015;
 * - noise sigma 2, the first 6 of 300 lines with their own noise seeds: over the 300
 *   the worst point of a line reached 0.072, 0.047, 0.058 px (median 0.042, 0.028,
 *   0.030) and the RMS over a line's points 0.027, 0.022, 0.021 px; bounds about 1.5x
 *   those: 0.1, 0.07, 0.085 and 0.04, 0.033, 0.032. */
static void straight_edges_are_located_to_a_few_hundredths(void **state)
{
    (void)state;
    static const double clean = 0.015, noisy[3] = {0.1, 0.07, 0.085}, noisy_rms[3] = {0.04, 0.033, 0.032};
    for (int k = 0; k < 120; k += 5) {
        double angle = k * (SYN_PI / 120) + 0.05, offset = 0.0173 * k - (int)(0.0173 * k);
        for (int scale = DC_SUBPIXEL_NARROW; scale <= DC_SUBPIXEL_FAR; scale++) {
            line_error e = edge_line_error(31.0 + offset, 32.0 - offset / 2, angle, 0, 1, (dc_subpixel_scale)scale);
            assert_true(e.count > 30);
            assert_true(e.worst < clean);
        }
    }
    for (int k = 0; k < 6; k++) {
        double angle = 0.3 + 0.53 * k, x0 = 30.37 + 0.071 * k;
        uint64_t seed = (uint64_t)k + 1;
        for (int scale = DC_SUBPIXEL_NARROW; scale <= DC_SUBPIXEL_FAR; scale++) {
            line_error e = edge_line_error(x0, 31.81, angle, 2.0, seed, (dc_subpixel_scale)scale);
            assert_true(e.count > 30);
            assert_true(e.worst < noisy[scale]);
            assert_true(e.rms < noisy_rms[scale]);
        }
    }
}

static void gradient_kernels_have_the_documented_gain(void **state)
{
    (void)state;
    enum { W = 24, H = 24 };
    static uint8_t px[W * H];
    dc_image img;
    dc_image_init(&img, W, H, W, px);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            px[y * W + x] = (uint8_t)(5 * x + 2 * y);
    int32_t gx, gy;
    dc_subpixel_gradient(&img, 12, 11, &gx, &gy);
    /* A ramp of slope 1 gives sum(k * deriv9[k]) = 128 times the smoothing gain. */
    assert_int_equal(gx, 5 * 128 * 256);
    assert_int_equal(gy, 2 * 128 * 256);
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            px[y * W + x] = x >= 12 ? 255 : 0;
    dc_subpixel_gradient(&img, 12, 11, &gx, &gy);
    assert_int_equal(gx, 255 * 35 * 256); /* the documented maximum */
    assert_int_equal(gy, 0);
}

/* The 9-tap derivative kernel along a line of pixels, and for a 45 deg edge
 * (pixel values depending on x + y only) the derivative convolved with the
 * smoothing kernel along x + y. */
static const double deriv9[9] = {-1, -6, -14, -14, 0, 14, 14, 6, 1};
static const double smooth9[9] = {1, 8, 28, 56, 70, 56, 28, 8, 1};

/* A sharp straight edge (no blur: only the pixel's area blurs it), contrast
 * 200, at lattice position c: the pixel values along its normal. Axis: a
 * pixel centred n px from the edge is covered over a ramp of 1 px. Diagonal:
 * the index is k = x + y and the edge the line x + y = c, which a pixel cuts
 * in a quadratic ramp over k - c in [-1, 1]. */
static double sharp_edge_value(double k, double c, int diagonal)
{
    double q = k - c;
    if (!diagonal)
        return 200 * (q < -0.5 ? 0 : q > 0.5 ? 1 : q + 0.5);
    if (q <= -1)
        return 0;
    if (q >= 1)
        return 200;
    return 200 * (q < 0 ? (1 + q) * (1 + q) / 2 : 1 - (1 - q) * (1 - q) / 2);
}

/* Squared 9-tap gradient magnitude at lattice index k of that edge. */
static uint64_t sharp_edge_mag2(int k, double c, int diagonal)
{
    double kernel[17] = {0};
    int taps = diagonal ? 17 : 9;
    if (diagonal) {
        for (int a = 0; a < 9; a++)
            for (int b = 0; b < 9; b++)
                kernel[a + b] += deriv9[a] * smooth9[b];
    } else {
        for (int a = 0; a < 9; a++)
            kernel[a] = deriv9[a] * 256; /* the smoothing across sums a constant */
    }
    double g = 0;
    for (int j = 0; j < taps; j++)
        g += kernel[j] * sharp_edge_value(k + j - taps / 2, c, diagonal);
    return (uint64_t)(g * g + 0.5);
}

/* On a sharp edge the log-parabola's vertex lies beyond the edge (away from
 * the centre sample) by up to 0.022 step along an axis and 0.0033 along a diagonal;
 * dc_subpixel_unlock takes most of that off, as the model behind its tables
 * (tests/bench/gen_subpixel_bias.py) predicts. */
static void unlock_removes_the_pixel_locking_of_sharp_edges(void **state)
{
    (void)state;
    for (int diagonal = 0; diagonal <= 1; diagonal++) {
        int m = diagonal ? 2 : 1; /* lattice indices per step */
        double worst_raw = 0, worst = 0;
        for (double p = -0.5; p <= 0.5; p += 1.0 / 64) {
            double c = 40 + p * m; /* the edge, p steps from the sample at index 40 */
            uint64_t mb = sharp_edge_mag2(40 - m, c, diagonal), mh = sharp_edge_mag2(40, c, diagonal);
            uint64_t ma = sharp_edge_mag2(40 + m, c, diagonal);
            dc_q16 t = dc_subpixel_offset(mb, mh, ma);
            int32_t bend = dc_subpixel_bend(mb, mh, ma);
            dc_q16 u = dc_subpixel_unlock(t, bend, DC_SUBPIXEL_WIDE, diagonal);
            double raw = syn_abs(t / 65536.0 - p), fixed = syn_abs(u / 65536.0 - p);
            worst_raw = raw > worst_raw ? raw : worst_raw;
            worst = fixed > worst ? fixed : worst;
        }
        assert_true(worst_raw > (diagonal ? 0.003 : 0.02));
        assert_true(worst < (diagonal ? 0.0008 : 0.0015));
    }
}

static void unlock_leaves_what_it_does_not_model(void **state)
{
    (void)state;
    /* no peak, or a vertex beyond half a step: unchanged */
    assert_int_equal(dc_subpixel_unlock(20000, 0, DC_SUBPIXEL_WIDE, 0), 20000);
    assert_int_equal(dc_subpixel_unlock(20000, 5000, DC_SUBPIXEL_WIDE, 1), 20000);
    assert_int_equal(dc_subpixel_unlock(40000, -80000, DC_SUBPIXEL_WIDE, 0), 40000);
    assert_int_equal(dc_subpixel_unlock(-40000, -80000, DC_SUBPIXEL_NARROW, 0), -40000);
    for (int scale = DC_SUBPIXEL_NARROW; scale <= DC_SUBPIXEL_FAR; scale++)
        for (int diagonal = 0; diagonal <= 1; diagonal++)
            for (int32_t bend = -400000; bend < 0; bend += 7919)
                for (dc_q16 t = 0; t < 32768; t += 1013) {
                    dc_q16 u = dc_subpixel_unlock(t, bend, (dc_subpixel_scale)scale, diagonal);
                    /* odd in t, zero at t = 0, and a correction of at most 0.05 step */
                    assert_int_equal(dc_subpixel_unlock(-t, bend, (dc_subpixel_scale)scale, diagonal), -u);
                    assert_true(u - t <= 3277 && t - u <= 3277);
                    if (t == 0)
                        assert_int_equal(u, 0);
                }
    /* a wide Gaussian edge (sigma 1.6 px: bend -0.56) is left within 0.0005 step */
    assert_true(syn_abs(dc_subpixel_unlock(16384, -36900, DC_SUBPIXEL_WIDE, 0) - 16384) < 33);
}

/* Any (t, bend) a caller can pass, down to the int32 extremes: no overflow
 * (run under UBSan by make c-test-asan), no table index out of range (ASan),
 * unchanged outside the modelled half step or without a peak, and inside it
 * a correction of at most 0.05 step, odd in t, that keeps the sign of t. */
static void unlock_is_defined_over_the_whole_int32_range(void **state)
{
    (void)state;
    static const int32_t edge_t[] = {INT32_MIN, INT32_MIN + 1, -65536 * 2, -65537, -65536, -32769, -32768,
                                     -32767, -1, 0, 1, 32767, 32768, 32769, 65536, 65537, INT32_MAX - 1,
                                     INT32_MAX};
    static const int32_t edge_bend[] = {INT32_MIN, INT32_MIN + 1, -(1 << 30), -(1 << 24), -(1 << 20),
                                        -400000, -65536, -4096, -2, -1, 0, 1, 65536, INT32_MAX};
    const int n_t = (int)(sizeof edge_t / sizeof edge_t[0]), n_b = (int)(sizeof edge_bend / sizeof edge_bend[0]);
    for (int scale = DC_SUBPIXEL_NARROW; scale <= DC_SUBPIXEL_FAR; scale++)
        for (int diagonal = 0; diagonal <= 1; diagonal++) {
            /* the extremes, and a sweep of both over their full range */
            for (int64_t i = -(n_t + 4096); i < n_t + 4096; i++) {
                int32_t t = i < -n_t      ? (int32_t)((i + n_t) * 1048573 + 2048 * 1048573)
                            : i < 0       ? edge_t[-i - 1]
                            : i < n_t     ? edge_t[i]
                                          : (int32_t)(i - n_t - 2048) * 16;
                for (int64_t j = 0; j < n_b + 257; j++) {
                    int32_t bend = j < n_b ? edge_bend[j] : (int32_t)((j - n_b) * -8388607);
                    dc_q16 u = dc_subpixel_unlock(t, bend, (dc_subpixel_scale)scale, diagonal);
                    int64_t a = t < 0 ? -(int64_t)t : t;
                    if (bend >= 0 || a >= DC_Q16_ONE / 2) {
                        assert_int_equal(u, t);
                        continue;
                    }
                    assert_true((int64_t)u - t <= 3277 && (int64_t)t - u <= 3277);
                    assert_int_equal(dc_subpixel_unlock(-t, bend, (dc_subpixel_scale)scale, diagonal), -u);
                    /* never across the centre sample */
                    assert_true(t >= 0 ? u >= 0 : u <= 0);
                }
            }
        }
}

DC_TEST_MAIN(
    cmocka_unit_test(log2_matches_reference_within_a_q16_step),
    cmocka_unit_test(vertex_of_a_gaussian_is_exact),
    cmocka_unit_test(straight_edges_are_located_to_a_few_hundredths),
    cmocka_unit_test(gradient_kernels_have_the_documented_gain),
    cmocka_unit_test(unlock_removes_the_pixel_locking_of_sharp_edges),
    cmocka_unit_test(unlock_leaves_what_it_does_not_model),
    cmocka_unit_test(unlock_is_defined_over_the_whole_int32_range))
