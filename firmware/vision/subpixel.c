#include "firmware/vision/subpixel.h"

#include "firmware/vision/canny.h"
#include "firmware/vision/sobel.h"

/* log2(1 + i / 256) in Q16, i = 0 .. 256. */
static const int32_t log2_table[257] = {
    0, 369, 736, 1102, 1466, 1829, 2190, 2551, 2909, 3267, 3623, 3978,
    4331, 4683, 5034, 5384, 5732, 6079, 6425, 6769, 7112, 7454, 7795, 8134,
    8473, 8810, 9146, 9480, 9814, 10146, 10477, 10807, 11136, 11464, 11791, 12116,
    12440, 12764, 13086, 13407, 13727, 14046, 14363, 14680, 14996, 15310, 15624, 15937,
    16248, 16559, 16868, 17177, 17484, 17791, 18096, 18401, 18704, 19007, 19308, 19609,
    19909, 20207, 20505, 20802, 21098, 21393, 21687, 21980, 22272, 22564, 22854, 23144,
    23433, 23720, 24007, 24293, 24579, 24863, 25146, 25429, 25711, 25992, 26272, 26551,
    26830, 27108, 27384, 27660, 27936, 28210, 28484, 28757, 29029, 29300, 29571, 29840,
    30109, 30378, 30645, 30912, 31178, 31443, 31707, 31971, 32234, 32496, 32758, 33019,
    33279, 33538, 33797, 34055, 34312, 34569, 34825, 35080, 35334, 35588, 35841, 36094,
    36346, 36597, 36847, 37097, 37346, 37595, 37842, 38090, 38336, 38582, 38827, 39072,
    39316, 39559, 39802, 40044, 40286, 40527, 40767, 41006, 41246, 41484, 41722, 41959,
    42196, 42432, 42667, 42902, 43137, 43370, 43603, 43836, 44068, 44300, 44530, 44761,
    44990, 45220, 45448, 45676, 45904, 46131, 46357, 46583, 46809, 47034, 47258, 47482,
    47705, 47928, 48150, 48372, 48593, 48813, 49034, 49253, 49472, 49691, 49909, 50127,
    50344, 50560, 50776, 50992, 51207, 51422, 51636, 51850, 52063, 52276, 52488, 52700,
    52911, 53122, 53332, 53542, 53751, 53960, 54169, 54377, 54584, 54791, 54998, 55204,
    55410, 55615, 55820, 56025, 56229, 56432, 56635, 56838, 57040, 57242, 57443, 57644,
    57845, 58045, 58245, 58444, 58643, 58841, 59039, 59237, 59434, 59631, 59827, 60023,
    60219, 60414, 60609, 60803, 60997, 61190, 61384, 61576, 61769, 61961, 62152, 62343,
    62534, 62725, 62915, 63104, 63294, 63483, 63671, 63859, 64047, 64234, 64421, 64608,
    64794, 64980, 65166, 65351, 65536,
};

#if defined(__GNUC__) || defined(__clang__)
static inline int top_bit64(uint64_t v) { return 63 - __builtin_clzll(v); }
#else
static inline int top_bit64(uint64_t v) { return 63 - dc_clz64(v); }
#endif

int32_t dc_subpixel_log2_q16(uint64_t v)
{
    if (v == 0)
        return 0;
    int e = top_bit64(v);
    uint64_t m = v << (63 - e);                    /* normalise: top bit to bit 63 */
    uint32_t index = (uint32_t)(m >> 55) & 0xFFu;  /* 8 mantissa bits after the leading one */
    uint32_t frac = (uint32_t)(m >> 39) & 0xFFFFu; /* the next 16, for interpolation */
    int32_t lo = log2_table[index], hi = log2_table[index + 1];
    int32_t mant = lo + (int32_t)(((int64_t)(hi - lo) * frac + 32768) >> 16);
    return e * 65536 + mant;
}

/* The vertex offset from the three logs (dc_subpixel_offset). */
static dc_q16 offset_from_logs(int64_t lb, int64_t lh, int64_t la)
{
    int64_t curvature = lb - 2 * lh + la; /* < 0 at a maximum, as dc_subpixel_bend */
    if (curvature >= 0)
        return 0;
    dc_q16 t = dc_q16_ratio(lb - la, 2 * curvature);
    if (t > DC_Q16_ONE)
        t = DC_Q16_ONE;
    if (t < -DC_Q16_ONE)
        t = -DC_Q16_ONE;
    return t;
}

dc_q16 dc_subpixel_offset(uint64_t mag2_before, uint64_t mag2_here, uint64_t mag2_after)
{
    /* log of mag2 is twice log |g|: the factor cancels in the ratio. */
    if (mag2_before == 0 || mag2_after == 0)
        return 0;
    return offset_from_logs(dc_subpixel_log2_q16(mag2_before), dc_subpixel_log2_q16(mag2_here),
                            dc_subpixel_log2_q16(mag2_after));
}

/* Binomial smoothing [1 8 28 56 70 56 28 8 1] (sum 256) and its derivative
 * [1 6 15 20 15 6 1] * [-1 0 1] = [-1 -6 -14 -14 0 14 14 6 1], oriented so
 * that gx > 0 where the image brightens towards +x. Written out with their
 * symmetries: half the multiplications of a plain 9-tap loop. */
static inline int32_t smooth9(int32_t a0, int32_t a1, int32_t a2, int32_t a3, int32_t a4, int32_t a5, int32_t a6,
                              int32_t a7, int32_t a8)
{
    return (a0 + a8) + 8 * (a1 + a7) + 28 * (a2 + a6) + 56 * (a3 + a5) + 70 * a4;
}

static inline int32_t deriv9(int32_t a0, int32_t a1, int32_t a2, int32_t a3, int32_t a5, int32_t a6, int32_t a7,
                             int32_t a8)
{
    return (a8 - a0) + 6 * (a7 - a1) + 14 * ((a6 - a2) + (a5 - a3));
}

#define SMOOTH9(v, k) smooth9(v[k], v[k + 1], v[k + 2], v[k + 3], v[k + 4], v[k + 5], v[k + 6], v[k + 7], v[k + 8])
#define DERIV9(v, k) deriv9(v[k], v[k + 1], v[k + 2], v[k + 3], v[k + 5], v[k + 6], v[k + 7], v[k + 8])

/* The 5-tap pair (blur + Sobel, sobel.h): smoothing [1 4 6 4 1] and
 * derivative [-1 -2 0 2 1]. */
#define SMOOTH5(v, k) ((v)[(k)] + (v)[(k) + 4] + 4 * ((v)[(k) + 1] + (v)[(k) + 3]) + 6 * (v)[(k) + 2])
#define DERIV5(v, k) (2 * ((v)[(k) + 3] - (v)[(k) + 1]) + ((v)[(k) + 4] - (v)[(k)]))

static uint64_t mag2_of(int32_t gx, int32_t gy) { return (uint64_t)((int64_t)gx * gx + (int64_t)gy * gy); }

/* Keeps gradient c of the three across the edge: its squared magnitude, and
 * the components of the middle one. */
static inline void keep_gradient(int32_t c, int32_t hx, int32_t hy, uint64_t mag2[3], int32_t *gx, int32_t *gy)
{
    mag2[c] = mag2_of(hx, hy);
    if (c == 1) {
        *gx = hx;
        *gy = hy;
    }
}

/* Smoothing and derivative sums across 9 rows, for n consecutive columns;
 * inlined with a constant n, so gcc vectorises it. The smoothing sum fits
 * uint16 (<= 255 * 256) and the derivative int16 (|d| <= 255 * 35). */
static inline void column_sums(const dc_image *img, int32_t x0, int32_t y0, int32_t n, int32_t *s, int32_t *d)
{
    const uint8_t *r[9];
    for (int32_t j = 0; j < 9; j++)
        r[j] = dc_image_row(img, y0 + j) + x0;
    uint16_t s16[11];
    int16_t d16[11];
    for (int32_t i = 0; i < n; i++) {
        uint16_t a0 = r[0][i], a1 = r[1][i], a2 = r[2][i], a3 = r[3][i], a4 = r[4][i];
        uint16_t a5 = r[5][i], a6 = r[6][i], a7 = r[7][i], a8 = r[8][i];
        s16[i] = (uint16_t)((a0 + a8) + 8 * (a1 + a7) + 28 * (a2 + a6) + 56 * (a3 + a5) + 70 * a4);
        d16[i] = (int16_t)((a8 - a0) + 6 * (a7 - a1) + 14 * ((a6 - a2) + (a5 - a3)));
    }
    for (int32_t i = 0; i < n; i++) {
        s[i] = s16[i];
        d[i] = d16[i];
    }
}

void dc_subpixel_gradient(const dc_image *img, int32_t x, int32_t y, int32_t *gx, int32_t *gy)
{
    int32_t s[9], d[9];
    column_sums(img, x - 4, y - 4, 9, s, d);
    *gx = DERIV9(s, 0);
    *gy = SMOOTH9(d, 0);
}

/* Gradients at (x - 1 .. x + 1, y) from the column sums of one 11x9 window
 * (the kernels are separable, so the numbers equal dc_subpixel_gradient's). */
static void gradients_along_x(const dc_image *img, int32_t x, int32_t y, uint64_t mag2[3], int32_t *gx,
                              int32_t *gy)
{
    int32_t s[11], d[11];
    column_sums(img, x - 5, y - 4, 11, s, d);
    for (int32_t c = 0; c < 3; c++)
        keep_gradient(c, DERIV9(s, c), SMOOTH9(d, c), mag2, gx, gy);
}

/* The same along y, from the row sums of a 9x11 window, or (narrow) of a
 * 5x7 window with the 5-tap kernels. */
static void gradients_along_y(const dc_image *img, int32_t x, int32_t y, int wide, uint64_t mag2[3], int32_t *gx,
                              int32_t *gy)
{
    int32_t half = wide ? 4 : 2, s[11], d[11];
    for (int32_t j = 0; j < 2 * half + 3; j++) {
        const uint8_t *r = dc_image_row(img, y - half - 1 + j) + x - half;
        s[j] = wide ? SMOOTH9(r, 0) : SMOOTH5(r, 0);
        d[j] = wide ? DERIV9(r, 0) : DERIV5(r, 0);
    }
    for (int32_t c = 0; c < 3; c++)
        keep_gradient(c, wide ? SMOOTH9(d, c) : SMOOTH5(d, c), wide ? DERIV9(s, c) : DERIV5(s, c), mag2, gx, gy);
}

/* The 5-tap (blur + Sobel, sobel.h) counterpart along x, for dots too
 * small for the 9-tap support: column sums of a 7x5 window. */
static void narrow_along_x(const dc_image *img, int32_t x, int32_t y, uint64_t mag2[3], int32_t *gx, int32_t *gy)
{
    int32_t s[7], d[7];
    const uint8_t *r0 = dc_image_row(img, y - 2) + x - 3, *r1 = dc_image_row(img, y - 1) + x - 3;
    const uint8_t *r2 = dc_image_row(img, y) + x - 3, *r3 = dc_image_row(img, y + 1) + x - 3;
    const uint8_t *r4 = dc_image_row(img, y + 2) + x - 3;
    for (int32_t i = 0; i < 7; i++) {
        s[i] = r0[i] + r4[i] + 4 * (r1[i] + r3[i]) + 6 * r2[i];
        d[i] = 2 * (r3[i] - r1[i]) + (r4[i] - r0[i]);
    }
    for (int32_t c = 0; c < 3; c++)
        keep_gradient(c, DERIV5(s, c), SMOOTH5(d, c), mag2, gx, gy);
}

static uint64_t mag2_at(const dc_image *img, int32_t x, int32_t y, int wide, int32_t *gx, int32_t *gy)
{
    if (wide)
        dc_subpixel_gradient(img, x, y, gx, gy);
    else
        dc_sobel_at(img, x, y, gx, gy);
    return mag2_of(*gx, *gy);
}

int32_t dc_subpixel_bend(uint64_t mag2_before, uint64_t mag2_here, uint64_t mag2_after)
{
    return dc_subpixel_log2_q16(mag2_before) - 2 * dc_subpixel_log2_q16(mag2_here) +
           dc_subpixel_log2_q16(mag2_after);
}

void dc_subpixel_edge(const dc_image *img, int32_t x, int32_t y, uint32_t dir, dc_subpixel_scale scale,
                      dc_edge_point *out)
{
    int32_t dx, dy, gx = 0, gy = 0;
    uint64_t m[3];
    dc_canny_step(dir, &dx, &dy);
    int wide = scale != DC_SUBPIXEL_NARROW;
    int32_t reach = 1;
    if (scale == DC_SUBPIXEL_FAR && x > DC_SUBPIXEL_MARGIN && y > DC_SUBPIXEL_MARGIN &&
        x < img->width - 1 - DC_SUBPIXEL_MARGIN && y < img->height - 1 - DC_SUBPIXEL_MARGIN)
        reach = 2;
    if (reach == 1 && dir == DC_DIR_X) {
        if (wide)
            gradients_along_x(img, x, y, m, &gx, &gy);
        else
            narrow_along_x(img, x, y, m, &gx, &gy);
    } else if (reach == 1 && dir == DC_DIR_Y) {
        gradients_along_y(img, x, y, wide, m, &gx, &gy);
    } else { /* diagonal or two-step samples share no kernel sums */
        int32_t ux, uy;
        m[0] = mag2_at(img, x - reach * dx, y - reach * dy, wide, &ux, &uy);
        m[2] = mag2_at(img, x + reach * dx, y + reach * dy, wide, &ux, &uy);
        m[1] = mag2_at(img, x, y, wide, &gx, &gy);
    }
    dc_q16 t = 0;
    int32_t bend = 0;
    if (m[0] && m[2]) {
        int64_t lb = dc_subpixel_log2_q16(m[0]), lh = dc_subpixel_log2_q16(m[1]);
        int64_t la = dc_subpixel_log2_q16(m[2]);
        bend = (int32_t)(lb - 2 * lh + la);
        t = dc_subpixel_unlock(offset_from_logs(lb, lh, la), bend,
                               reach == 2 ? DC_SUBPIXEL_FAR : wide ? DC_SUBPIXEL_WIDE : DC_SUBPIXEL_NARROW,
                               dir == DC_DIR_DIAG || dir == DC_DIR_ANTI);
    }
    t *= reach;
    out->x = dc_q16_from_int(x) + t * dx;
    out->y = dc_q16_from_int(y) + t * dy;
    out->bend = bend;
    if (wide) { /* to the 5-tap range */
        gx = (int32_t)dc_shr_round(gx, 8);
        gy = (int32_t)dc_shr_round(gy, 8);
    }
    out->gx = (int16_t)gx;
    out->gy = (int16_t)gy;
    out->mag2 = (uint32_t)(gx * gx + gy * gy);
}
