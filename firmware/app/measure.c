#include "firmware/app/measure.h"

#include "common/fixed.h"

int dc_measure_ready(const dc_calib *c) { return c != NULL && c->has_pose && c->has_table; }

static int64_t div_round(int64_t num, int64_t den)
{
    if (den < 0) {
        num = -num;
        den = -den;
    }
    return num >= 0 ? (num + den / 2) / den : -((-num + den / 2) / den);
}

static int64_t mul_q30(int64_t a, int64_t b_q30) { return dc_shr_round(a * b_q30, 30); }

int dc_measure_point(const dc_calib *c, dc_q16 u, dc_q16 v, int64_t *x_mm_q16, int64_t *y_mm_q16)
{
    dc_q16 ui, vi;
    if (dc_calib_undistort(c, u, v, &ui, &vi) != 0)
        return -1;
    /* Intrinsics from Q32.32 to Q16.16: steps of 1.5e-5 px, far below noise. */
    int64_t fx = dc_shr_round(c->fx, 16), fy = dc_shr_round(c->fy, 16);
    int64_t cx = dc_shr_round(c->cx, 16), cy = dc_shr_round(c->cy, 16), skew = dc_shr_round(c->skew, 16);
    if (fx <= 0 || fy <= 0)
        return -1;
    int64_t ray_y = div_round(((int64_t)vi - cy) * DC_Q30_ONE, fy); /* Q30 */
    int64_t ray_x = div_round(((int64_t)ui - cx - mul_q30(skew, ray_y)) * DC_Q30_ONE, fx);
    const dc_q30 *R = c->rotation;
    /* Columns of R: the plane's X and Y axes and its normal, in the camera frame. */
    int64_t t[3];
    for (int i = 0; i < 3; i++)
        t[i] = dc_shr_round(c->translation_mm[i], 16); /* Q16 mm */
    int64_t dist_q16 = mul_q30(t[0], R[2]) + mul_q30(t[1], R[5]) + mul_q30(t[2], R[8]);
    int64_t along_q30 = mul_q30(ray_x, R[2]) + mul_q30(ray_y, R[5]) + R[8];
    /* The plane must be in front along the ray, not near-parallel to it. */
    if (along_q30 == 0 || (along_q30 > 0) != (dist_q16 > 0) ||
        (along_q30 < 0 ? -along_q30 : along_q30) < (DC_Q30_ONE >> 12))
        return -1;
    int64_t depth_q16 = div_round(dist_q16 * DC_Q30_ONE, along_q30); /* ray (x, y, 1) scale, mm */
    int64_t p[3] = {mul_q30(depth_q16, ray_x) - t[0], mul_q30(depth_q16, ray_y) - t[1], depth_q16 - t[2]};
    *x_mm_q16 = mul_q30(p[0], R[0]) + mul_q30(p[1], R[3]) + mul_q30(p[2], R[6]);
    *y_mm_q16 = mul_q30(p[0], R[1]) + mul_q30(p[1], R[4]) + mul_q30(p[2], R[7]);
    return 0;
}

int dc_measure_dot(const dc_calib *c, const dc_blob *e, dc_q16 *x_mm, dc_q16 *y_mm, dc_q16 *radius_mm)
{
    if (!dc_measure_ready(c) || e == NULL)
        return -1;
    dc_q30 cs, sn;
    dc_cos_sin_q30(e->angle_deg, &cs, &sn);
    int64_t a = e->major / 2, b = e->minor / 2; /* semi-axes, Q16 px */
    /* Axis ends, in the order major+, major-, minor+, minor-. */
    int64_t du[4] = {mul_q30(a, cs), -mul_q30(a, cs), -mul_q30(b, sn), mul_q30(b, sn)};
    int64_t dv[4] = {mul_q30(a, sn), -mul_q30(a, sn), mul_q30(b, cs), -mul_q30(b, cs)};
    int64_t mx, my, px[4], py[4];
    if (dc_measure_point(c, e->u, e->v, &mx, &my) != 0)
        return -1;
    for (int k = 0; k < 4; k++) {
        if (dc_measure_point(c, dc_sat32(e->u + du[k]), dc_sat32(e->v + dv[k]), &px[k], &py[k]) != 0)
            return -1;
        px[k] -= mx; /* relative to the mapped ellipse centre: small numbers */
        py[k] -= my;
    }
    /* Perpendicular bisectors of the chords 0-1 and 2-3:
     * 2 (P1 - P0) . O = |P1|^2 - |P0|^2, likewise for 2-3. Q16 mm, Q32 mm^2. */
    int64_t m11 = 2 * (px[1] - px[0]), m12 = 2 * (py[1] - py[0]);
    int64_t m21 = 2 * (px[3] - px[2]), m22 = 2 * (py[3] - py[2]);
    int64_t e1 = px[1] * px[1] + py[1] * py[1] - px[0] * px[0] - py[0] * py[0];
    int64_t e2 = px[3] * px[3] + py[3] * py[3] - px[2] * px[2] - py[2] * py[2];
    int64_t det = m11 * m22 - m12 * m21; /* Q32 */
    int64_t ox = 0, oy = 0;
    /* A nearly flat ellipse has almost parallel chords: keep the centre then. */
    int64_t scale = (m11 < 0 ? -m11 : m11) + (m12 < 0 ? -m12 : m12) + (m21 < 0 ? -m21 : m21) + (m22 < 0 ? -m22 : m22);
    if (scale > 0 && (det < 0 ? -det : det) > (scale / 64) * (scale / 64)) {
        /* e (Q32) * m (Q16) / det (Q32) = Q16; the products stay below 2^60
         * for dots up to about 30 mm across. */
        ox = div_round(dc_shr_round(e1, 16) * m22 - dc_shr_round(e2, 16) * m12, dc_shr_round(det, 16));
        oy = div_round(dc_shr_round(e2, 16) * m11 - dc_shr_round(e1, 16) * m21, dc_shr_round(det, 16));
    }
    int64_t r_sum = 0;
    for (int k = 0; k < 4; k++) {
        int64_t dx = px[k] - ox, dy = py[k] - oy;
        r_sum += (int64_t)dc_isqrt64((uint64_t)(dx * dx + dy * dy)); /* Q16 */
    }
    int64_t x = mx + ox, y = my + oy;
    if (x > INT32_MAX || x < INT32_MIN || y > INT32_MAX || y < INT32_MIN)
        return -1;
    *x_mm = (dc_q16)x;
    *y_mm = (dc_q16)y;
    *radius_mm = dc_sat32((r_sum + 2) / 4);
    return 0;
}
