#include "firmware/vision/ellipse.h"

#include <string.h>

#define UNIT_BITS 15 /* normalised coordinates are Q15 in [-2^15, 2^15] */
#define SUM_SHIFT 13 /* products are scaled down before summing: 2^60 / 2^13 per point */
#define ROW_BITS 28  /* solver rows keep their largest entry in [2^27, 2^28) */
#define SOLVE_MAX_N 6

static uint64_t abs64(int64_t v) { return v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v; }

static int bit_length(uint64_t v)
{
    int b = 0;
    while (v) {
        v >>= 1;
        b++;
    }
    return b;
}

/* Scales a row (an equation, so the solution is unchanged) so that its
 * largest entry has exactly ROW_BITS bits. Returns 0 if the row is all zero. */
static int normalise_row(int64_t *row, int count)
{
    uint64_t m = 0;
    for (int j = 0; j < count; j++)
        m = abs64(row[j]) > m ? abs64(row[j]) : m;
    if (m == 0)
        return 0;
    int shift = bit_length(m) - ROW_BITS;
    for (int j = 0; j < count; j++)
        row[j] = shift > 0 ? dc_shr_round(row[j], (unsigned)shift) : row[j] * ((int64_t)1 << -shift);
    return 1;
}

int dc_ellipse_solve(int64_t *a, int64_t *b, int n, int64_t *x_q28)
{
    if (n < 1 || n > SOLVE_MAX_N)
        return -1;
    int64_t m[SOLVE_MAX_N][SOLVE_MAX_N + 1];
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++)
            m[i][j] = a[i * n + j];
        m[i][n] = b[i];
        if (!normalise_row(m[i], n + 1))
            return -1;
    }
    for (int k = 0; k < n; k++) {
        int pivot = k;
        for (int i = k + 1; i < n; i++)
            if (abs64(m[i][k]) > abs64(m[pivot][k]))
                pivot = i;
        if (m[pivot][k] == 0)
            return -1;
        if (pivot != k) {
            int64_t tmp[SOLVE_MAX_N + 1];
            memcpy(tmp, m[k], sizeof tmp);
            memcpy(m[k], m[pivot], sizeof tmp);
            memcpy(m[pivot], tmp, sizeof tmp);
        }
        for (int i = k + 1; i < n; i++) {
            /* |factor| <= 1 by the pivot choice: Q30 keeps the products in 2^58. */
            int64_t factor = (m[i][k] * ((int64_t)1 << 30)) / m[k][k];
            for (int j = k; j <= n; j++)
                m[i][j] -= dc_shr_round(factor * m[k][j], 30);
            m[i][k] = 0;
            if (!normalise_row(m[i] + k + 1, n - k))
                return -1;
        }
    }
    for (int k = n - 1; k >= 0; k--) {
        /* Entries < 2^28 and |x| <= 2^31 keep every product below 2^59. */
        int64_t num = m[k][n] * ((int64_t)1 << 28);
        for (int j = k + 1; j < n; j++)
            num -= m[k][j] * x_q28[j];
        uint64_t den = abs64(m[k][k]);
        if (den == 0 || abs64(num) / den >= ((uint64_t)1 << 31))
            return -1;
        x_q28[k] = num / m[k][k];
    }
    return 0;
}

/* A Q28 unit-coordinate value in Q16 px, given the normalising shift. */
static int64_t unit_q28_to_px_q16(int64_t v, int shift)
{
    int s = 28 - UNIT_BITS - shift; /* unit = 2^(UNIT_BITS + shift) Q16 px */
    return s >= 0 ? dc_shr_round(v, (unsigned)s) : v * ((int64_t)1 << -s);
}

int dc_ellipse_fit(const dc_edge_point *pts, uint32_t n, dc_ellipse *out)
{
    memset(out, 0, sizeof *out);
    if (n < 6)
        return -1;
    uint32_t step = (n + DC_ELLIPSE_MAX_POINTS - 1) / DC_ELLIPSE_MAX_POINTS;
    int64_t sx = 0, sy = 0;
    uint32_t used = 0;
    for (uint32_t i = 0; i < n; i += step, used++) {
        sx += pts[i].x;
        sy += pts[i].y;
    }
    int64_t mx = sx / (int64_t)used, my = sy / (int64_t)used;
    uint64_t spread = 0;
    for (uint32_t i = 0; i < n; i += step) {
        uint64_t ax = abs64(pts[i].x - mx), ay = abs64(pts[i].y - my);
        spread = ax > spread ? ax : spread;
        spread = ay > spread ? ay : spread;
    }
    if (spread < 16) /* all points within 1/4096 px */
        return -1;
    int shift = bit_length(spread) - UNIT_BITS;
    if (shift < 0)
        shift = 0;

    /* Normal equations of e = w + z . p, w = X^2 + Y^2, every z entry Q30
     * (|z| <= 2^30, |w| <= 2^31): products stay below 2^61, and summed after
     * dropping SUM_SHIFT bits they stay below 2^61 for the 2^13 points. */
    int64_t s[5][5] = {{0}}, r[5] = {0};
    for (uint32_t i = 0; i < n; i += step) {
        int64_t X = dc_shr_round(pts[i].x - mx, (unsigned)shift);
        int64_t Y = dc_shr_round(pts[i].y - my, (unsigned)shift);
        int64_t z[5] = {X * X - Y * Y, X * Y, X * ((int64_t)1 << UNIT_BITS), Y * ((int64_t)1 << UNIT_BITS),
                        (int64_t)1 << (2 * UNIT_BITS)};
        int64_t w = X * X + Y * Y;
        for (int a = 0; a < 5; a++) {
            for (int b = a; b < 5; b++)
                s[a][b] += (z[a] * z[b]) >> SUM_SHIFT;
            r[a] -= (z[a] * w) >> SUM_SHIFT;
        }
    }
    for (int a = 0; a < 5; a++)
        for (int b = 0; b < a; b++)
            s[a][b] = s[b][a];
    int64_t p[5];
    if (dc_ellipse_solve(&s[0][0], r, 5, p) != 0)
        return -1;

    const int64_t one = (int64_t)1 << 28;
    /* An ellipse under A + C = 2 has A, C in (0, 2), so |A - 1| < 1, and
     * B^2 < 4 A C <= 4, so |B| < 2. Rejecting the rest (hyperbolas) first
     * also keeps the Q28 products below from overflowing int64. */
    if (abs64(p[0]) >= (uint64_t)one || abs64(p[1]) >= 2 * (uint64_t)one)
        return -1;
    int64_t A = one + p[0], B = p[1], C = one - p[0], D = p[2], E = p[3], F = p[4];
    int64_t det = (4 * A * C - B * B) >> 28; /* Q28, > 0 for an ellipse */
    if (det <= 0)
        return -1;
    int64_t x0 = (B * E - 2 * C * D) / det; /* Q56 / Q28 = Q28 */
    int64_t y0 = (B * D - 2 * A * E) / det;
    if (abs64(x0) > ((uint64_t)4 << 28) || abs64(y0) > ((uint64_t)4 << 28))
        return -1;
    int64_t f_centre = F + dc_shr_round(D * x0 + E * y0, 29); /* conic value at the centre */
    if (f_centre >= 0)
        return -1;
    /* Eigenvalues of [[A, B/2], [B/2, C]] are 1 +- sqrt(a^2 + b^2/4). */
    int64_t root = (int64_t)dc_isqrt64((uint64_t)(p[0] * p[0]) + (uint64_t)(p[1] * p[1] / 4));
    int64_t lambda_min = one - root, lambda_max = one + root;
    if (lambda_min <= 0)
        return -1;
    int64_t semi2_major = ((-f_centre) << 28) / lambda_min; /* Q28 unit^2 */
    int64_t semi2_minor = ((-f_centre) << 28) / lambda_max;
    if (semi2_major > ((int64_t)64 << 28))
        return -1;
    int64_t semi_major = dc_isqrt64((uint64_t)semi2_major << 28); /* Q28 */
    int64_t semi_minor = dc_isqrt64((uint64_t)semi2_minor << 28);

    dc_q16 half_angle = dc_atan2_deg_q16(B, 2 * p[0]) / 2;
    dc_q16 angle = half_angle + 90 * DC_Q16_ONE;
    if (angle >= 180 * DC_Q16_ONE)
        angle -= 180 * DC_Q16_ONE;

    /* Residual: Sampson distance |Q| / |grad Q| per point, in unit
     * coordinates: Q in Q30, the gradient in Q15, so d^2 = Q^2 / |g|^2 is Q30. */
    uint64_t sum_d2 = 0;
    for (uint32_t i = 0; i < n; i += step) {
        int64_t X = dc_shr_round(pts[i].x - mx, (unsigned)shift);
        int64_t Y = dc_shr_round(pts[i].y - my, (unsigned)shift);
        int64_t q = ((A * (X * X)) >> 28) + ((B * (X * Y)) >> 28) + ((C * (Y * Y)) >> 28) +
                    ((D * X + E * Y) >> (28 - UNIT_BITS)) + F * ((int64_t)1 << (2 * UNIT_BITS - 28));
        int64_t gx = (2 * A * X + B * Y) >> 28, gy = (B * X + 2 * C * Y) >> 28;
        gx += D >> (28 - UNIT_BITS);
        gy += E >> (28 - UNIT_BITS);
        uint64_t g2 = (uint64_t)(gx * gx + gy * gy);
        if (g2 == 0)
            continue;
        uint64_t aq = abs64(q);
        uint64_t q2 = aq >= ((uint64_t)1 << 31) ? (uint64_t)1 << 62 : aq * aq;
        sum_d2 += q2 / g2;
    }
    uint64_t rms_unit = dc_isqrt64(sum_d2 / used); /* Q30 -> Q15 unit */

    out->cx = dc_sat32(mx + unit_q28_to_px_q16(x0, shift));
    out->cy = dc_sat32(my + unit_q28_to_px_q16(y0, shift));
    out->major = dc_sat32(2 * unit_q28_to_px_q16(semi_major, shift));
    out->minor = dc_sat32(2 * unit_q28_to_px_q16(semi_minor, shift));
    out->angle_deg = angle;
    out->residual = dc_sat32((int64_t)(rms_unit << shift)); /* Q15 unit = Q16 px >> shift */
    out->used = used;
    return 0;
}
