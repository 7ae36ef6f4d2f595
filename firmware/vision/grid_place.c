#include "firmware/vision/grid_place.h"

/* The matrices M: the four rotations, each also after a unit shear,
 * because under strong foreshortening of a rotated board a dot's four
 * nearest neighbours can include a diagonal one, and the lattice then grows
 * on a sheared basis. Determinant +1 keeps the ordering right-handed.
 * Matrix 4 g + r is S_g times rotation r. The placement searches use the
 * first MATRIX_COUNT (S_0 = identity and the four unit shears); the other
 * S_g (every integer matrix of determinant 1 with entries within +-3, one
 * per class under rotation) are for coded boards, whose windows tell which
 * one a lattice grew on (grid_coded.c): at close range and strong tilt a
 * dot's nearest neighbours can be two or three steps along one axis, or a
 * far diagonal, rather than its neighbours along the other axis. */
#define MATRIX_COUNT 20
static const int8_t matrices[DC_GRID_MATRIX_ALL][4] = {
    {1, 0, 0, 1}, {0, -1, 1, 0}, {-1, 0, 0, -1}, {0, 1, -1, 0}, /* S = {1, 0, 0, 1} */
    {1, 1, 0, 1}, {1, -1, 1, 0}, {-1, -1, 0, -1}, {-1, 1, -1, 0}, /* S = {1, 1, 0, 1} */
    {1, -1, 0, 1}, {-1, -1, 1, 0}, {-1, 1, 0, -1}, {1, 1, -1, 0}, /* S = {1, -1, 0, 1} */
    {1, 0, 1, 1}, {0, -1, 1, -1}, {-1, 0, -1, -1}, {0, 1, -1, 1}, /* S = {1, 0, 1, 1} */
    {1, 0, -1, 1}, {0, -1, 1, 1}, {-1, 0, 1, -1}, {0, 1, -1, -1}, /* S = {1, 0, -1, 1} */
    {0, -1, 1, 2}, {-1, 0, 2, -1}, {0, 1, -1, -2}, {1, 0, -2, 1}, /* S = {0, -1, 1, 2} */
    {0, 1, -1, 2}, {1, 0, 2, 1}, {0, -1, 1, -2}, {-1, 0, -2, -1}, /* S = {0, 1, -1, 2} */
    {1, -2, 0, 1}, {-2, -1, 1, 0}, {-1, 2, 0, -1}, {2, 1, -1, 0}, /* S = {1, -2, 0, 1} */
    {1, 2, 0, 1}, {2, -1, 1, 0}, {-1, -2, 0, -1}, {-2, 1, -1, 0}, /* S = {1, 2, 0, 1} */
    {1, -1, -1, 2}, {-1, -1, 2, 1}, {-1, 1, 1, -2}, {1, 1, -2, -1}, /* S = {1, -1, -1, 2} */
    {1, 1, 1, 2}, {1, -1, 2, -1}, {-1, -1, -1, -2}, {-1, 1, -2, 1}, /* S = {1, 1, 1, 2} */
    {2, -1, -1, 1}, {-1, -2, 1, 1}, {-2, 1, 1, -1}, {1, 2, -1, -1}, /* S = {2, -1, -1, 1} */
    {2, 1, 1, 1}, {1, -2, 1, -1}, {-2, -1, -1, -1}, {-1, 2, -1, 1}, /* S = {2, 1, 1, 1} */
    {0, -1, 1, 3}, {-1, 0, 3, -1}, {0, 1, -1, -3}, {1, 0, -3, 1}, /* S = {0, -1, 1, 3} */
    {0, 1, -1, 3}, {1, 0, 3, 1}, {0, -1, 1, -3}, {-1, 0, -3, -1}, /* S = {0, 1, -1, 3} */
    {3, -1, 1, 0}, {-1, -3, 0, -1}, {-3, 1, -1, 0}, {1, 3, 0, 1}, /* S = {3, -1, 1, 0} */
    {3, 1, -1, 0}, {1, -3, 0, 1}, {-3, -1, 1, 0}, {-1, 3, 0, -1}, /* S = {3, 1, -1, 0} */
    {1, -2, -1, 3}, {-2, -1, 3, 1}, {-1, 2, 1, -3}, {2, 1, -3, -1}, /* S = {1, -2, -1, 3} */
    {1, -1, -2, 3}, {-1, -1, 3, 2}, {-1, 1, 2, -3}, {1, 1, -3, -2}, /* S = {1, -1, -2, 3} */
    {1, 1, 2, 3}, {1, -1, 3, -2}, {-1, -1, -2, -3}, {-1, 1, -3, 2}, /* S = {1, 1, 2, 3} */
    {1, 2, 1, 3}, {2, -1, 3, -1}, {-1, -2, -1, -3}, {-2, 1, -3, 1}, /* S = {1, 2, 1, 3} */
    {3, -2, -1, 1}, {-2, -3, 1, 1}, {-3, 2, 1, -1}, {2, 3, -1, -1}, /* S = {3, -2, -1, 1} */
    {3, -1, -2, 1}, {-1, -3, 1, 2}, {-3, 1, 2, -1}, {1, 3, -1, -2}, /* S = {3, -1, -2, 1} */
    {3, 1, 2, 1}, {1, -3, 1, -2}, {-3, -1, -2, -1}, {-1, 3, -1, 2}, /* S = {3, 1, 2, 1} */
    {3, 2, 1, 1}, {2, -3, 1, -1}, {-3, -2, -1, -1}, {-2, 3, -1, 1}, /* S = {3, 2, 1, 1} */
    {2, -3, -1, 2}, {-3, -2, 2, 1}, {-2, 3, 1, -2}, {3, 2, -2, -1}, /* S = {2, -3, -1, 2} */
    {2, -1, -3, 2}, {-1, -2, 2, 3}, {-2, 1, 3, -2}, {1, 2, -2, -3}, /* S = {2, -1, -3, 2} */
    {2, 1, 3, 2}, {1, -2, 2, -3}, {-2, -1, -3, -2}, {-1, 2, -2, 3}, /* S = {2, 1, 3, 2} */
    {2, 3, 1, 2}, {3, -2, 2, -1}, {-2, -3, -1, -2}, {-3, 2, -2, 1}, /* S = {2, 3, 1, 2} */
};

const int8_t *dc_grid_matrix(int32_t m) { return matrices[m]; }

static void rotate(int32_t m, int32_t s, int32_t t, int32_t *rs, int32_t *rt)
{
    const int8_t *a = matrices[m];
    *rs = a[0] * s + a[1] * t;
    *rt = a[2] * s + a[3] * t;
}

/* Inverse of matrix m applied to (s, t): det is 1, so the adjugate. */
static void unrotate(int32_t m, int32_t s, int32_t t, int32_t *rs, int32_t *rt)
{
    const int8_t *a = matrices[m];
    *rs = a[3] * s - a[1] * t;
    *rt = -a[2] * s + a[0] * t;
}

/* Board dot (row, col) in lattice coordinates (see grid.h). */
static void board_point(const dc_target *tg, int32_t row, int32_t col, int32_t *s, int32_t *t)
{
    if (tg->kind == DC_GRID_ASYMMETRIC) {
        int32_t x = 2 * col + (row & 1), y = row;
        *s = (x + y) / 2;
        *t = (y - x) / 2;
    } else {
        *s = col;
        *t = row;
    }
}

/* Inverse of board_point: 1 and (row, col) when (s, t) is a board dot. */
static int board_index(const dc_target *tg, int32_t s, int32_t t, int32_t *row, int32_t *col)
{
    int32_t r, c;
    if (tg->kind == DC_GRID_ASYMMETRIC) {
        int32_t x = s - t, y = s + t;
        if (y < 0 || x < (y & 1))
            return 0;
        r = y;
        c = (x - (y & 1)) / 2;
    } else {
        r = t;
        c = s;
    }
    if (r < 0 || c < 0 || r >= tg->rows || c >= tg->cols)
        return 0;
    *row = r;
    *col = c;
    return 1;
}

/* Lattice node of board dot (row, col) under p, or -1. */
int32_t dc_grid_placed_node(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p,
                            int32_t row, int32_t col)
{
    int32_t s, t;
    dc_grid_placed_cell(tg, p, row, col, &s, &t);
    return dc_grid_cell(lat, s, t);
}

static int board_covered(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p)
{
    for (int32_t r = 0; r < tg->rows; r++)
        for (int32_t c = 0; c < tg->cols; c++)
            if (dc_grid_placed_node(lat, tg, p, r, c) < 0)
                return 0;
    return 1;
}

int dc_grid_placed_board(const dc_target *tg, const dc_grid_placement *p, int32_t s, int32_t t, int32_t *row,
                         int32_t *col)
{
    int32_t bs, bt;
    unrotate(p->m, s - p->ts, t - p->tt, &bs, &bt);
    return board_index(tg, bs, bt, row, col);
}

/* Every lattice node lands on a board dot under p. */
int dc_grid_placement_inside(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p)
{
    for (uint32_t i = 0; i < lat->node_count; i++) {
        int32_t s, t, row, col;
        unrotate(p->m, lat->nodes[i].s - p->ts, lat->nodes[i].t - p->tt, &s, &t);
        if (!board_index(tg, s, t, &row, &col))
            return 0;
    }
    return 1;
}

/* Bounding box of the board's lattice points under matrix rot. */
static void rotated_bbox(const dc_target *tg, int32_t rot, int32_t *smin, int32_t *smax, int32_t *tmin,
                         int32_t *tmax)
{
    *smin = *tmin = INT32_MAX;
    *smax = *tmax = INT32_MIN;
    for (int32_t r = 0; r < tg->rows; r++)
        for (int32_t c = 0; c < tg->cols; c += (r == 0 || r == tg->rows - 1) ? 1 : tg->cols - 1) {
            int32_t s, t, rs, rt;
            board_point(tg, r, c, &s, &t);
            rotate(rot, s, t, &rs, &rt);
            *smin = rs < *smin ? rs : *smin;
            *smax = rs > *smax ? rs : *smax;
            *tmin = rt < *tmin ? rt : *tmin;
            *tmax = rt > *tmax ? rt : *tmax;
            if (tg->cols == 1)
                break;
        }
}

#define SMOOTH_MAX_PCT 30 /* second difference at most this share of the half span */

/* 1 when the dots a, b, c (lattice nodes, or -1) that should be equally
 * spaced on a line are nearly so: |a - 2b + c| <= 30 % of |c - a| / 2.
 * True dots stay below ~16 % even under strong perspective and barrel
 * distortion (measured on renders and the real photos); a clutter blob
 * standing in for a dot, or a lattice that joined clutter, does not. */
int dc_grid_triple_smooth(const dc_grid_lattice *lat, int32_t a, int32_t b, int32_t c)
{
    if (a < 0 || b < 0 || c < 0)
        return 1;
    const dc_blob *pa = &lat->blobs[lat->nodes[a].blob], *pb = &lat->blobs[lat->nodes[b].blob],
                  *pc = &lat->blobs[lat->nodes[c].blob];
    /* Q24.8 keeps the squares times 200^2 within int64 */
    int64_t du = ((int64_t)pa->u - 2 * (int64_t)pb->u + pc->u) >> 8;
    int64_t dv = ((int64_t)pa->v - 2 * (int64_t)pb->v + pc->v) >> 8;
    int64_t su = ((int64_t)pc->u - pa->u) >> 8, sv = ((int64_t)pc->v - pa->v) >> 8;
    /* |d| <= pct/100 * |s|/2  <=>  |d|^2 * 200^2 <= pct^2 * |s|^2 */
    return (du * du + dv * dv) * 40000 <= (int64_t)SMOOTH_MAX_PCT * SMOOTH_MAX_PCT * (su * su + sv * sv);
}

/* Every row and column of the placed board is smooth (see triple_smooth).
 * adots columns are checked two rows apart, where dots share an X. */
int dc_grid_placement_smooth(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p)
{
    int32_t dr = tg->kind == DC_GRID_ASYMMETRIC ? 2 : 1;
    for (int32_t r = 0; r < tg->rows; r++)
        for (int32_t c = 0; c < tg->cols; c++) {
            int32_t here = dc_grid_placed_node(lat, tg, p, r, c);
            if (here < 0)
                continue;
            if (c > 0 && c + 1 < tg->cols) {
                int32_t left = dc_grid_placed_node(lat, tg, p, r, c - 1);
                int32_t right = dc_grid_placed_node(lat, tg, p, r, c + 1);
                if (!dc_grid_triple_smooth(lat, left, here, right))
                    return 0;
            }
            if (r >= dr && r + dr < tg->rows) {
                int32_t up = dc_grid_placed_node(lat, tg, p, r - dr, c);
                int32_t down = dc_grid_placed_node(lat, tg, p, r + dr, c);
                if (!dc_grid_triple_smooth(lat, up, here, down))
                    return 0;
            }
        }
    return 1;
}

/* Every lattice node lands on a board dot under p, and every board row and
 * every board column holds one at least. An adots board's columns are its
 * 2 COLS positions along X (2 col + row % 2), not its col indices: a lattice
 * missing the last dot of every odd row reaches every col index, yet an
 * even-row board seen without it is turned onto itself by a half turn. */
static int placement_covers(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p)
{
    uint8_t row_hit[DC_TARGET_MAX_SIDE] = {0}, x_hit[2 * DC_TARGET_MAX_SIDE] = {0};
    int32_t adots = tg->kind == DC_GRID_ASYMMETRIC;
    int32_t rows = 0, xs = 0;
    for (uint32_t i = 0; i < lat->node_count; i++) {
        int32_t s, t, row, col;
        unrotate(p->m, lat->nodes[i].s - p->ts, lat->nodes[i].t - p->tt, &s, &t);
        if (!board_index(tg, s, t, &row, &col))
            return 0;
        int32_t x = adots ? 2 * col + (row & 1) : col;
        rows += !row_hit[row];
        xs += !x_hit[x];
        row_hit[row] = x_hit[x] = 1;
    }
    return rows == tg->rows && xs == (adots ? 2 : 1) * tg->cols;
}

enum { PLACE_FULL, PLACE_INSIDE, PLACE_COVERING };

/* The placements, over every rotation, that pass the smoothness check and
 * give every board dot a node (full), put every lattice node on the board
 * (inside), or also reach every board row and column (covering); writes the
 * first cap and returns how many passed. A full placement keeps the board's
 * box inside the lattice's, the others the lattice's inside the board's:
 * the same translation bounds, swapped. */
static uint32_t find_placements(const dc_grid_lattice *lat, const dc_target *tg, int mode, dc_grid_placement *out,
                                uint32_t cap)
{
    int full = mode == PLACE_FULL;
    uint32_t n = 0;
    for (int32_t rot = 0; rot < MATRIX_COUNT; rot++) {
        int32_t smin, smax, tmin, tmax;
        rotated_bbox(tg, rot, &smin, &smax, &tmin, &tmax);
        int32_t s_lo = lat->smin - smin, s_hi = lat->smax - smax, t_lo = lat->tmin - tmin, t_hi = lat->tmax - tmax;
        if (!full) {
            int32_t s = s_lo, t = t_lo;
            s_lo = s_hi;
            s_hi = s;
            t_lo = t_hi;
            t_hi = t;
        }
        for (int32_t ts = s_lo; ts <= s_hi; ts++)
            for (int32_t tt = t_lo; tt <= t_hi; tt++) {
                dc_grid_placement p = {rot, ts, tt};
                int fits = full                      ? board_covered(lat, tg, &p)
                           : mode == PLACE_COVERING ? placement_covers(lat, tg, &p)
                                                    : dc_grid_placement_inside(lat, tg, &p);
                if (fits && dc_grid_placement_smooth(lat, tg, &p)) {
                    if (n < cap)
                        out[n] = p;
                    n++;
                }
            }
    }
    return n;
}

uint32_t dc_grid_find_full_placements(const dc_grid_lattice *lat, const dc_target *tg, dc_grid_placement *out,
                                      uint32_t cap)
{
    uint32_t n = find_placements(lat, tg, PLACE_FULL, out, cap);
    return n < cap ? n : cap;
}

uint32_t dc_grid_find_partial_placements(const dc_grid_lattice *lat, const dc_target *tg, dc_grid_placement *out,
                                         uint32_t cap)
{
    return find_placements(lat, tg, PLACE_INSIDE, out, cap);
}

uint32_t dc_grid_find_covering_placements(const dc_grid_lattice *lat, const dc_target *tg,
                                          dc_grid_placement *out, uint32_t cap)
{
    return find_placements(lat, tg, PLACE_COVERING, out, cap);
}

void dc_grid_placed_cell(const dc_target *tg, const dc_grid_placement *p, int32_t row, int32_t col, int32_t *s,
                         int32_t *t)
{
    int32_t bs, bt;
    board_point(tg, row, col, &bs, &bt);
    rotate(p->m, bs, bt, s, t);
    *s += p->ts;
    *t += p->tt;
}
