/* The coverage integral: scene radiance per pixel before blur, light, noise. */
#include <math.h>

#include "firmware/hal/emu/render/render_internal.h"

/* Pixel edges curve (distortion) by far less than this fraction of their
 * length between corners; every conservative test below widens by it. */
#define EDGE_SLACK 0.01

/* fmin/fmax are library calls with NaN rules; these compile to minsd/maxsd. */
static inline double dmin(double a, double b) { return a < b ? a : b; }
static inline double dmax(double a, double b) { return a > b ? a : b; }

int dc_emu_ray_to_board_init(dc_emu_ray_to_board *h, const dc_emu_pose *pose)
{
    /* ray ~ M (X, Y, 1) with M = [r1 r2 t]; invert by the adjugate so that
     * the third output is exactly 1/depth. */
    const double *R = pose->R;
    double a = R[0], b = R[1], c = pose->t[0];
    double d = R[3], e = R[4], f = pose->t[1];
    double g = R[6], k = R[7], l = pose->t[2];
    double det = a * (e * l - f * k) - b * (d * l - f * g) + c * (d * k - e * g);
    if (!(fabs(det) > 1e-12 * (fabs(c) + fabs(f) + fabs(l))))
        return -1; /* the plane passes through the camera centre */
    double *m = h->m;
    m[0] = (e * l - f * k) / det;
    m[1] = (c * k - b * l) / det;
    m[2] = (b * f - c * e) / det;
    m[3] = (f * g - d * l) / det;
    m[4] = (a * l - c * g) / det;
    m[5] = (c * d - a * f) / det;
    m[6] = (d * k - e * g) / det;
    m[7] = (b * g - a * k) / det;
    m[8] = (a * e - b * d) / det;
    return 0;
}

static inline double board_w(const dc_emu_ray_to_board *h, double x, double y)
{
    return h->m[6] * x + h->m[7] * y + h->m[8];
}

/* Returns 0 and the board point, or -1 when the ray misses the plane. */
static inline int ray_board(const dc_emu_ray_to_board *h, double x, double y, double *bx, double *by)
{
    const double *m = h->m;
    double w = m[6] * x + m[7] * y + m[8];
    if (!(w > 0.0))
        return -1;
    *bx = (m[0] * x + m[1] * y + m[2]) / w;
    *by = (m[3] * x + m[4] * y + m[5]) / w;
    return 0;
}

/* Cubic (Lagrange, 4 corners) interpolation of a ray half-way between
 * corners: exact for cubics, so the error is a fourth-derivative term. */
static const double HALF_W[4] = {-1.0 / 16.0, 9.0 / 16.0, 9.0 / 16.0, -1.0 / 16.0};

/* Biquadratic patch over a pixel: P(s, t) = sum E[k][m] s^k t^m for board x
 * and y, s, t in [-1, 1] across the pixel, through the 3x3 half-pixel
 * lattice of exact-or-cubic rays mapped to the board. */
typedef struct {
    double ex[3][3], ey[3][3];
} patch;

static int pixel_patch(const dc_renderer *r, const dc_emu_ray_to_board *h, int32_t i, int32_t j, patch *pt)
{
    const dc_emu_raymap *map = &r->rays;
    double lx[3][3], ly[3][3]; /* [t][s] ray lattice */
    for (int b = 0; b < 2; b++)
        for (int a = 0; a < 2; a++) {
            const double *c = dc_emu_raymap_at(map, i + 1 + a, j + 1 + b);
            lx[2 * b][2 * a] = c[0];
            ly[2 * b][2 * a] = c[1];
        }
    double cx = 0.0, cy = 0.0;
    double tx[2] = {0.0, 0.0}, ty[2] = {0.0, 0.0}, sx[2] = {0.0, 0.0}, sy[2] = {0.0, 0.0};
    for (int q = 0; q < 4; q++) {
        for (int e = 0; e < 2; e++) {
            const double *row = dc_emu_raymap_at(map, i + q, j + 1 + e); /* along a horizontal edge */
            tx[e] += HALF_W[q] * row[0];
            ty[e] += HALF_W[q] * row[1];
            const double *col = dc_emu_raymap_at(map, i + 1 + e, j + q); /* along a vertical edge */
            sx[e] += HALF_W[q] * col[0];
            sy[e] += HALF_W[q] * col[1];
        }
        for (int p = 0; p < 4; p++) {
            const double *c = dc_emu_raymap_at(map, i + p, j + q);
            double w = HALF_W[p] * HALF_W[q];
            cx += w * c[0];
            cy += w * c[1];
        }
    }
    lx[0][1] = tx[0];
    ly[0][1] = ty[0];
    lx[2][1] = tx[1];
    ly[2][1] = ty[1];
    lx[1][0] = sx[0];
    ly[1][0] = sy[0];
    lx[1][2] = sx[1];
    ly[1][2] = sy[1];
    lx[1][1] = cx;
    ly[1][1] = cy;

    double fx[3][3], fy[3][3];
    for (int b = 0; b < 3; b++)
        for (int a = 0; a < 3; a++)
            if (ray_board(h, lx[b][a], ly[b][a], &fx[b][a], &fy[b][a]) != 0)
                return -1;
    /* Quadratic through nodes -1, 0, 1: f0 + s (f1 - f-1)/2 + s^2 (f1 - 2 f0 + f-1)/2. */
    double cxs[3][3], cys[3][3]; /* [t node][power of s] */
    for (int b = 0; b < 3; b++) {
        cxs[b][0] = fx[b][1];
        cxs[b][1] = 0.5 * (fx[b][2] - fx[b][0]);
        cxs[b][2] = 0.5 * (fx[b][2] - 2.0 * fx[b][1] + fx[b][0]);
        cys[b][0] = fy[b][1];
        cys[b][1] = 0.5 * (fy[b][2] - fy[b][0]);
        cys[b][2] = 0.5 * (fy[b][2] - 2.0 * fy[b][1] + fy[b][0]);
    }
    for (int k = 0; k < 3; k++) {
        pt->ex[k][0] = cxs[1][k];
        pt->ex[k][1] = 0.5 * (cxs[2][k] - cxs[0][k]);
        pt->ex[k][2] = 0.5 * (cxs[2][k] - 2.0 * cxs[1][k] + cxs[0][k]);
        pt->ey[k][0] = cys[1][k];
        pt->ey[k][1] = 0.5 * (cys[2][k] - cys[0][k]);
        pt->ey[k][2] = 0.5 * (cys[2][k] - 2.0 * cys[1][k] + cys[0][k]);
    }
    return 0;
}

/* Coefficients in s of the patch along the sample row at t. */
static inline void patch_row(const patch *pt, double t, double cx[3], double cy[3])
{
    for (int k = 0; k < 3; k++) {
        cx[k] = pt->ex[k][0] + t * (pt->ex[k][1] + t * pt->ex[k][2]);
        cy[k] = pt->ey[k][0] + t * (pt->ey[k][1] + t * pt->ey[k][2]);
    }
}

int dc_emu_pixel_samples(const dc_renderer *r, const dc_emu_ray_to_board *h, int32_t i, int32_t j, int32_t ss,
                     double *xy)
{
    patch pt;
    if (pixel_patch(r, h, i, j, &pt) != 0)
        return -1;
    for (int b = 0; b < ss; b++) {
        double cx[3], cy[3];
        patch_row(&pt, -1.0 + (2.0 * b + 1.0) / ss, cx, cy);
        for (int a = 0; a < ss; a++) {
            double s = -1.0 + (2.0 * a + 1.0) / ss;
            xy[2 * (b * ss + a)] = cx[0] + s * (cx[1] + s * cx[2]);
            xy[2 * (b * ss + a) + 1] = cy[0] + s * (cy[1] + s * cy[2]);
        }
    }
    return 0;
}

typedef struct {
    const dc_emu_board *board;
    float dot_level, board_level;
    double background;
    int32_t ss;
    double offsets[DC_RENDER_MAX_SUPERSAMPLE];
} scene_levels;

/* Area fraction of a square cell (side 1, centred) on the side n.x <= t of
 * a straight edge with unit normal (a, b) = (|nx|, |ny|). */
static inline double cell_cut(double a, double b, double t)
{
    if (a < b) {
        double s = a;
        a = b;
        b = s;
    }
    double hi = 0.5 * (a + b), lo = 0.5 * (a - b);
    if (t >= hi)
        return 1.0;
    if (t <= -hi)
        return 0.0;
    if (t >= -lo && t <= lo)
        return 0.5 + t / a;
    double e = hi - fabs(t);
    double corner = e * e / (2.0 * a * b);
    return t > 0.0 ? 1.0 - corner : corner;
}

/* First moments (integrals of x and y) of the part n.x <= t of the square
 * cell [-1/2, 1/2]^2, n a unit vector of any signs: the cell clipped by the
 * half-plane (at most 5 vertices) and the polygon's moments. */
static void cell_cut_moments(double nx, double ny, double t, double m[2])
{
    static const double SX[4] = {-0.5, 0.5, 0.5, -0.5}, SY[4] = {-0.5, -0.5, 0.5, 0.5};
    double px[6], py[6];
    int n = 0;
    for (int k = 0; k < 4; k++) {
        int l = (k + 1) & 3;
        double fk = nx * SX[k] + ny * SY[k] - t, fl = nx * SX[l] + ny * SY[l] - t;
        if (fk <= 0.0) {
            px[n] = SX[k];
            py[n++] = SY[k];
        }
        if ((fk <= 0.0) != (fl <= 0.0)) {
            double q = fk / (fk - fl);
            px[n] = SX[k] + q * (SX[l] - SX[k]);
            py[n++] = SY[k] + q * (SY[l] - SY[k]);
        }
    }
    double mx = 0.0, my = 0.0;
    for (int k = 0; k < n; k++) {
        int l = k + 1 == n ? 0 : k + 1;
        double cr = px[k] * py[l] - px[l] * py[k];
        mx += (px[k] + px[l]) * cr;
        my += (py[k] + py[l]) * cr;
    }
    m[0] = mx / 6.0;
    m[1] = my / 6.0;
}

/* Fraction of a cell inside the half-plane d > 0 of one board edge, where
 * d (mm) has image gradient (gu, gv) mm per px; into m (when not NULL) the
 * part's first moments about the cell centre (cell units). */
static inline double edge_fraction(double d, double gu, double gv, double band, double cell, double *m)
{
    if (m != NULL)
        m[0] = m[1] = 0.0;
    if (d >= band)
        return 1.0;
    if (d <= -band)
        return 0.0;
    double gl = sqrt(gu * gu + gv * gv);
    if (!(gl > 0.0))
        return d > 0.0 ? 1.0 : 0.0;
    double t = d / (gl * cell), f = cell_cut(fabs(gu) / gl, fabs(gv) / gl, t);
    if (m != NULL && f > 0.0 && f < 1.0)
        cell_cut_moments(-gu / gl, -gv / gl, t, m);
    return f;
}

/* Product rule for the board's four edges: fraction f = f1 f2 f3 f4 and
 * moment M = sum_k M_k prod_{l != k} f_l (exact for one cut edge, and for
 * two when they are along the axes). */
static inline void board_edge(double d, double gu, double gv, double band, double cell, double *f, double *m,
                              int want)
{
    double mk[2];
    double fk = edge_fraction(d, gu, gv, band, cell, want ? mk : NULL);
    if (want) {
        m[0] = m[0] * fk + *f * mk[0];
        m[1] = m[1] * fk + *f * mk[1];
    }
    *f *= fk;
}

/* Mean radiance (into *mean) and the radiance of each cell (into cells, row
 * by row) of a pixel whose footprint may touch the candidate dots
 * (cx, cy, radius, then two scratch slots) or the board edge. The pixel is split into ss x ss
 * cells; a cell crossed by a dot's edge gets the exact area of the cell cut
 * by the edge's tangent line (signed distance from the board-plane circle,
 * scaled by the pixel's Jacobian), so the integral is exact for straight
 * edges and only curvature within a cell is left over. The board's outer
 * edges are treated the same way (a cell at a board corner takes the
 * product of the two edges' fractions). Returns -1 (and the background)
 * where the pixel does not see the plane. */
static int pixel_supersample(dc_renderer *r, const dc_emu_ray_to_board *h, const scene_levels *lv, int32_t i,
                             int32_t j, double *cand, int32_t n_cand, int check_rect, float bg, int moments,
                             float *mean)
{
    patch pt;
    if (pixel_patch(r, h, i, j, &pt) != 0) {
        *mean = bg;
        return -1;
    }
    const dc_emu_board *bd = lv->board;
    int32_t ss = lv->ss;
    double cell = 1.0 / ss; /* px */
    /* Board mm per image px at the pixel centre (s, t span 2 across a pixel). */
    double jux = 2.0 * pt.ex[1][0], juy = 2.0 * pt.ey[1][0];
    double jvx = 2.0 * pt.ex[0][1], jvy = 2.0 * pt.ey[0][1];
    double band = 0.5 * cell * (sqrt(jux * jux + juy * juy) + sqrt(jvx * jvx + jvy * jvy)) * 1.01;
    double contrast = lv->dot_level - lv->board_level;
    float *cells = r->cells, *cmu = r->cells_mu, *cmv = r->cells_mv;
    for (int32_t c = 0; c < n_cand; c++) {
        double *cd = cand + 5 * c;
        double outer = cd[2] + band, inner = cd[2] - band;
        cd[3] = outer * outer;
        cd[4] = inner > 0.0 ? inner * inner : -1.0;
    }
    double sum = 0.0;
    for (int b = 0; b < ss; b++) {
        double cx[3], cy[3];
        patch_row(&pt, lv->offsets[b], cx, cy);
        for (int a = 0; a < ss; a++) {
            double s = lv->offsets[a];
            double x = cx[0] + s * (cx[1] + s * cx[2]);
            double y = cy[0] + s * (cy[1] + s * cy[2]);
            int32_t n = b * ss + a;
            double on_board = 1.0, mb[2] = {0.0, 0.0}, md[2] = {0.0, 0.0};
            if (check_rect) {
                board_edge(x - bd->x_min, jux, jvx, band, cell, &on_board, mb, moments);
                board_edge(bd->x_max - x, -jux, -jvx, band, cell, &on_board, mb, moments);
                board_edge(y - bd->y_min, juy, jvy, band, cell, &on_board, mb, moments);
                board_edge(bd->y_max - y, -juy, -jvy, band, cell, &on_board, mb, moments);
                if (on_board == 0.0) {
                    sum += bg;
                    cells[n] = bg;
                    cmu[n] = cmv[n] = 0.0f;
                    continue;
                }
            }
            double frac = 0.0;
            for (int32_t c = 0; c < n_cand; c++) {
                const double *cd = cand + 5 * c;
                double dx = x - cd[0], dy = y - cd[1];
                double d2 = dx * dx + dy * dy;
                if (d2 >= cd[3])
                    continue;
                if (d2 <= cd[4]) {
                    frac = 1.0;
                    break;
                }
                double rad = cd[2], dist = sqrt(d2);
                if (!(dist > 0.0)) {
                    frac = 1.0;
                    break;
                }
                double nx = dx / dist, ny = dy / dist;
                double gu = nx * jux + ny * juy, gv = nx * jvx + ny * jvy; /* mm per px */
                double gl = sqrt(gu * gu + gv * gv);
                if (!(gl > 0.0)) {
                    frac = dist < rad ? 1.0 : 0.0;
                    break;
                }
                /* Inside is g = dist - rad < 0: the cell-unit offset of the
                 * tangent line is -g / (gl * cell). */
                double t = (rad - dist) / (gl * cell);
                frac = cell_cut(fabs(gu) / gl, fabs(gv) / gl, t);
                if (moments && frac > 0.0 && frac < 1.0)
                    cell_cut_moments(gu / gl, gv / gl, t, md);
                break;
            }
            double v = (1.0 - on_board) * bg + on_board * (lv->board_level + frac * contrast);
            sum += v;
            cells[n] = (float)v;
            if (moments) {
                /* Radiance bg + (board - bg) I_board + contrast I_board I_dot:
                 * its first moments, cell units to px. */
                double kb = lv->board_level - bg + frac * contrast, kd = contrast * on_board;
                cmu[n] = (float)(cell * (kb * mb[0] + kd * md[0]));
                cmv[n] = (float)(cell * (kb * mb[1] + kd * md[1]));
            }
        }
    }
    *mean = (float)(sum / (ss * ss));
    return 0;
}

/* Dots whose discs may reach the box [x0, x1] x [y0, y1], as (x, y, radius)
 * triples into out; returns how many. */
static int32_t dots_in_box(const dc_emu_board *bd, double x0, double x1, double y0, double y1, double *out)
{
    int32_t r0, r1, n = 0;
    if (!dc_emu_board_row_range(bd, y0, y1, &r0, &r1))
        return 0;
    for (int32_t row = r0; row <= r1; row++) {
        int32_t c0, c1;
        if (!dc_emu_board_col_range(bd, row, x0, x1, &c0, &c1))
            continue;
        for (int32_t col = c0; col <= c1; col++) {
            double cx, cy;
            dc_emu_board_dot_centre(bd, row, col, &cx, &cy);
            double rad = dc_emu_board_dot_radius(bd, row, col);
            double dx = dmax(dmax(x0 - cx, cx - x1), 0.0), dy = dmax(dmax(y0 - cy, cy - y1), 0.0);
            if (dx * dx + dy * dy < rad * rad) {
                if (out != NULL) {
                    out[3 * n] = cx;
                    out[3 * n + 1] = cy;
                    out[3 * n + 2] = rad;
                }
                n++;
            }
        }
    }
    return n;
}

typedef enum { TILE_BACKGROUND, TILE_BOARD, TILE_MIXED } tile_kind;

static tile_kind classify_tile(const dc_emu_ray_to_board *h, const dc_emu_board *bd, const double box[4])
{
    double bx[4], by[4];
    double rx[4] = {box[0], box[1], box[1], box[0]}, ry[4] = {box[2], box[2], box[3], box[3]};
    for (int c = 0; c < 4; c++)
        if (ray_board(h, rx[c], ry[c], &bx[c], &by[c]) != 0)
            return TILE_MIXED;
    /* A homography that keeps W' > 0 maps the ray box to a convex quad. */
    double x0 = dmin(dmin(bx[0], bx[1]), dmin(bx[2], bx[3])), x1 = dmax(dmax(bx[0], bx[1]), dmax(bx[2], bx[3]));
    double y0 = dmin(dmin(by[0], by[1]), dmin(by[2], by[3])), y1 = dmax(dmax(by[0], by[1]), dmax(by[2], by[3]));
    if (x1 < bd->x_min || x0 > bd->x_max || y1 < bd->y_min || y0 > bd->y_max)
        return TILE_BACKGROUND;
    if (x0 > bd->x_min && x1 < bd->x_max && y0 > bd->y_min && y1 < bd->y_max &&
        dots_in_box(bd, x0, x1, y0, y1, NULL) == 0)
        return TILE_BOARD;
    return TILE_MIXED;
}

/* Pixel by pixel through a tile that may hold edges. */
static int render_mixed_tile(dc_renderer *r, const dc_emu_ray_to_board *h, const scene_levels *lv, int32_t x0,
                             int32_t y0, int32_t x1, int32_t y1)
{
    const dc_emu_board *bd = lv->board;
    int32_t w = r->cam.width;
    if (dc_emu_raymap_ensure(&r->rays, &r->cam, x0, y0, x1 + 2, y1 + 2) != 0)
        return -1;
    int32_t tw = x1 - x0 + 1; /* corners per tile row */
    double *tb = r->tile_board;
    double tx0 = INFINITY, tx1 = -INFINITY, ty0 = INFINITY, ty1 = -INFINITY;
    for (int32_t l = y0; l <= y1; l++)
        for (int32_t k = x0; k <= x1; k++) {
            const double *ray = dc_emu_raymap_at(&r->rays, k + 1, l + 1);
            double *o = tb + 3 * ((l - y0) * tw + (k - x0));
            o[2] = board_w(h, ray[0], ray[1]);
            if (ray_board(h, ray[0], ray[1], &o[0], &o[1]) != 0) {
                o[2] = 0.0;
                continue;
            }
            tx0 = dmin(tx0, o[0]);
            tx1 = dmax(tx1, o[0]);
            ty0 = dmin(ty0, o[1]);
            ty1 = dmax(ty1, o[1]);
        }
    /* Every pixel's footprint lies in the corners' box widened by that
     * pixel's slack, which the tile's slack bounds. */
    int32_t n_tile = 0;
    if (tx0 <= tx1) {
        double teps = EDGE_SLACK * ((tx1 - tx0) + (ty1 - ty0)) + 1e-12 * (fabs(tx0) + fabs(ty0) + bd->pitch_mm);
        n_tile = dots_in_box(bd, tx0 - teps, tx1 + teps, ty0 - teps, ty1 + teps, r->tile_dots);
    }
    const double *td = r->tile_dots;
    double *cand = r->candidates;
    for (int32_t j = y0; j < y1; j++)
        for (int32_t i = x0; i < x1; i++) {
            const double *p00 = tb + 3 * ((j - y0) * tw + (i - x0));
            const double *p10 = p00 + 3, *p01 = p00 + 3 * tw, *p11 = p01 + 3;
            float *out = r->scene + (size_t)j * w + i;
            if (!(p00[2] > 0.0 && p10[2] > 0.0 && p01[2] > 0.0 && p11[2] > 0.0)) {
                *out = dc_emu_background_at(r, lv->background, i, j);
                continue;
            }
            double qx[4] = {p00[0], p10[0], p01[0], p11[0]}, qy[4] = {p00[1], p10[1], p01[1], p11[1]};
            double bx0 = dmin(dmin(qx[0], qx[1]), dmin(qx[2], qx[3]));
            double bx1 = dmax(dmax(qx[0], qx[1]), dmax(qx[2], qx[3]));
            double by0 = dmin(dmin(qy[0], qy[1]), dmin(qy[2], qy[3]));
            double by1 = dmax(dmax(qy[0], qy[1]), dmax(qy[2], qy[3]));
            double eps = EDGE_SLACK * ((bx1 - bx0) + (by1 - by0)) + 1e-12 * (fabs(bx0) + fabs(by0) + bd->pitch_mm);
            bx0 -= eps;
            bx1 += eps;
            by0 -= eps;
            by1 += eps;
            if (bx1 < bd->x_min || bx0 > bd->x_max || by1 < bd->y_min || by0 > bd->y_max) {
                *out = dc_emu_background_at(r, lv->background, i, j);
                continue;
            }
            int inside_rect = bx0 > bd->x_min && bx1 < bd->x_max && by0 > bd->y_min && by1 < bd->y_max;
            int32_t n = 0, inside_dot = 0;
            for (int32_t c = 0; c < n_tile; c++) {
                double cx = td[3 * c], cy = td[3 * c + 1], rad = td[3 * c + 2];
                double dx = dmax(dmax(bx0 - cx, cx - bx1), 0.0);
                double dy = dmax(dmax(by0 - cy, cy - by1), 0.0);
                if (dx * dx + dy * dy >= rad * rad)
                    continue;
                double far2 = 0.0;
                for (int q = 0; q < 4; q++)
                    far2 = dmax(far2, (qx[q] - cx) * (qx[q] - cx) + (qy[q] - cy) * (qy[q] - cy));
                double inner = rad - eps;
                if (inner > 0.0 && far2 < inner * inner) {
                    inside_dot = 1;
                    break;
                }
                cand[5 * n] = cx;
                cand[5 * n + 1] = cy;
                cand[5 * n + 2] = rad;
                n++;
            }
            if (inside_dot)
                *out = lv->dot_level;
            else if (n == 0 && inside_rect)
                *out = lv->board_level;
            else {
                float bg = dc_emu_background_at(r, lv->background, i, j);
                int blur = r->blur_radius > 0;
                if (pixel_supersample(r, h, lv, i, j, cand, n, !inside_rect, bg, blur, out) == 0 && blur)
                    dc_render_splat(r, i, j, *out);
                r->supersampled++;
            }
        }
    return 0;
}

int dc_render_coverage(dc_renderer *r, const dc_emu_board *board, const dc_emu_pose *pose, const dc_render_params *p)
{
    dc_emu_ray_to_board h;
    int32_t w = r->cam.width, hgt = r->cam.height;
    scene_levels lv;
    lv.board = board;
    lv.dot_level = (float)(p->light_dots ? p->bright : p->dark);
    lv.board_level = (float)(p->light_dots ? p->dark : p->bright);
    lv.background = p->background;
    lv.ss = p->supersample;
    for (int32_t a = 0; a < lv.ss; a++)
        lv.offsets[a] = -1.0 + (2.0 * a + 1.0) / lv.ss;
    r->supersampled = 0;
    int have_plane = dc_emu_ray_to_board_init(&h, pose) == 0;
    for (int32_t ty = 0; ty < r->rays.pty; ty++)
        for (int32_t tx = 0; tx < r->rays.ptx; tx++) {
            int32_t x0 = tx * DC_RENDER_TILE, y0 = ty * DC_RENDER_TILE;
            int32_t x1 = x0 + DC_RENDER_TILE < w ? x0 + DC_RENDER_TILE : w;
            int32_t y1 = y0 + DC_RENDER_TILE < hgt ? y0 + DC_RENDER_TILE : hgt;
            tile_kind kind = have_plane ? classify_tile(&h, board, r->rays.tile_box + 4 * ((size_t)ty * r->rays.ptx + tx))
                                        : TILE_BACKGROUND;
            size_t t = (size_t)ty * r->rays.ptx + tx;
            if (kind == TILE_MIXED) {
                int64_t before = r->supersampled;
                if (render_mixed_tile(r, &h, &lv, x0, y0, x1, y1) != 0)
                    return -1;
                float v0 = r->scene[(size_t)y0 * w + x0];
                /* A supersampled pixel may splat a blur correction (see
                 * dc_render_blur): its tile is never skipped by the blur. */
                int same = r->supersampled == before;
                for (int32_t j = y0; j < y1 && same; j++)
                    for (int32_t i = x0; i < x1; i++)
                        if (r->scene[(size_t)j * w + i] != v0) {
                            same = 0;
                            break;
                        }
                r->tile_uniform[t] = (uint8_t)same;
                r->tile_value[t] = v0;
                continue;
            }
            r->tile_uniform[t] = (uint8_t)(kind == TILE_BOARD || p->texture == 0.0);
            r->tile_value[t] = kind == TILE_BOARD ? lv.board_level : (float)p->background;
            for (int32_t j = y0; j < y1; j++) {
                float *row = r->scene + (size_t)j * w;
                if (kind == TILE_BOARD)
                    for (int32_t i = x0; i < x1; i++)
                        row[i] = lv.board_level;
                else
                    for (int32_t i = x0; i < x1; i++)
                        row[i] = dc_emu_background_at(r, lv.background, i, j);
            }
        }
    return 0;
}
