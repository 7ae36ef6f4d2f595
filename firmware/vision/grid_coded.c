#include "firmware/vision/grid_coded.h"

#include "common/coded.h"
#include "common/fixed.h"

#define UNREAD 2
/* q in Q8 (see grid_coded.h): small up to 1.3, big from 1.75; the two
 * classes sit at 1 and 2.25. */
#define SMALL_MAX_Q8 333
#define BIG_MIN_Q8 448
#define MISMATCH_SHARE 20 /* at most one read node in this many may disagree */
/* A sheared reading shares rows with the true one, so a few of its windows
 * can agree by the code's own structure; it only rivals the best reading
 * with two or more agreeing windows and at least a quarter of its votes. */
#define RIVAL_SHARE 4

/* The rotations of grid_place.c (its matrices 0..3) and its shears: its
 * matrix 4 g + r is shears[g] times rotations[r]. A lattice grown on the
 * basis (e_s, e_t + k e_s) or (e_s + k e_t, e_t) for |k| <= 3 is read. */
static const int8_t rotations[4][4] = {{1, 0, 0, 1}, {0, -1, 1, 0}, {-1, 0, 0, -1}, {0, 1, -1, 0}};
#define SHEARS (DC_GRID_MATRIX_ALL / 4)
static const int8_t shears[SHEARS][4] = {{1, 0, 0, 1},  {1, 1, 0, 1},  {1, -1, 0, 1}, {1, 0, 1, 1}, {1, 0, -1, 1},
                                         {1, 2, 0, 1},  {1, -2, 0, 1}, {1, 0, 2, 1},  {1, 0, -2, 1},
                                         {1, 3, 0, 1},  {1, -3, 0, 1}, {1, 0, 3, 1},  {1, 0, -3, 1}};

static size_t align16(size_t n) { return (n + 15u) & ~(size_t)15u; }

size_t dc_grid_coded_bytes(uint32_t count)
{
    size_t n = count ? count : 1;
    return align16(sizeof(dc_coded_table)) + align16(n) + align16(n * sizeof(dc_grid_placement)) + 48;
}

static const dc_blob *node_blob(const dc_grid_lattice *lat, int32_t node) { return &lat->blobs[lat->nodes[node].blob]; }

/* Image step along one lattice axis at node (s, t): central difference when
 * both neighbours are there, else one-sided; 0 when neither is. */
static int axis_vector(const dc_grid_lattice *lat, int32_t s, int32_t t, int32_t ds, int32_t dt, int64_t *u,
                       int64_t *v)
{
    int32_t f = dc_grid_cell(lat, s + ds, t + dt), b = dc_grid_cell(lat, s - ds, t - dt);
    int32_t here = dc_grid_cell(lat, s, t);
    if (f >= 0 && b >= 0) {
        *u = ((int64_t)node_blob(lat, f)->u - node_blob(lat, b)->u) / 2;
        *v = ((int64_t)node_blob(lat, f)->v - node_blob(lat, b)->v) / 2;
    } else if (f >= 0 || b >= 0) {
        int32_t o = f >= 0 ? f : b, sign = f >= 0 ? 1 : -1;
        *u = sign * ((int64_t)node_blob(lat, o)->u - node_blob(lat, here)->u);
        *v = sign * ((int64_t)node_blob(lat, o)->v - node_blob(lat, here)->v);
    } else {
        return 0;
    }
    return 1;
}

/* 0 small, 1 big, UNREAD (see grid_coded.h, step 1). rq2 is
 * (DIAMETER / PITCH)^2 in Q16. */
static uint8_t classify(const dc_grid_lattice *lat, uint32_t i, int64_t rq2)
{
    const dc_grid_node *n = &lat->nodes[i];
    int64_t su, sv, tu, tv;
    if (!axis_vector(lat, n->s, n->t, 1, 0, &su, &sv) || !axis_vector(lat, n->s, n->t, 0, 1, &tu, &tv))
        return UNREAD;
    int64_t cell = su * tv - sv * tu; /* Q32 px^2; coordinates below 2^29 keep it in int64 */
    if (cell < 0)
        cell = -cell;
    int64_t den = ((cell >> 16) * rq2) >> 16; /* the small dot's area x 4/pi, Q16 px^2 */
    if (den <= 0)
        return UNREAD;
    const dc_blob *b = &lat->blobs[n->blob];
    int64_t area = ((int64_t)b->major * b->minor) >> 16; /* x 4/pi, Q16 px^2 */
    int64_t q8 = (area << 8) / den;
    if (q8 <= SMALL_MAX_Q8)
        return 0;
    if (q8 >= BIG_MIN_Q8)
        return 1;
    return UNREAD;
}

/* Placement of the board on the lattice when the window with top-left
 * cell (a0, b0) in unsheared coordinates (lattice = shears[g] x unsheared)
 * reads board window (r0, c0) turned r times. */
static dc_grid_placement window_placement(int32_t g, int32_t a0, int32_t b0, int32_t r0, int32_t c0, int32_t r)
{
    /* board cell (a, b) of the window sits at window cell (i, j) = (b, 3 - a)
     * after one quarter turn (coded.h's dc_coded_rotate) */
    int32_t i = 0, j = 0;
    for (int32_t k = 0; k < r; k++) {
        int32_t ni = j, nj = 3 - i;
        i = ni;
        j = nj;
    }
    const int8_t *m = rotations[r], *h = shears[g];
    int32_t tu = a0 + j - (m[0] * c0 + m[1] * r0), tv = b0 + i - (m[2] * c0 + m[3] * r0);
    dc_grid_placement p;
    p.m = 4 * g + r;
    p.ts = h[0] * tu + h[1] * tv;
    p.tt = h[2] * tu + h[3] * tv;
    return p;
}

static int same_placement(const dc_grid_placement *a, const dc_grid_placement *b)
{
    return a->m == b->m && a->ts == b->ts && a->tt == b->tt;
}

dc_grid_coded_status dc_grid_coded_place(const dc_grid_lattice *lat, const dc_target *tg, dc_arena *arena,
                                         dc_grid_placement *out, dc_grid_coded_info *info)
{
    dc_grid_coded_info local;
    if (info == NULL)
        info = &local;
    info->classified = info->windows = info->matched = info->agreeing = info->mismatched = info->shear = 0;
    for (int k = 0; k < 4; k++)
        info->axes[k] = shears[0][k];
    if (lat->node_count < DC_GRID_CODED_MIN_DOTS)
        return DC_GRID_CODED_TOO_FEW;
    size_t mark = dc_arena_mark(arena);
    dc_coded_table *table = dc_arena_alloc(arena, sizeof *table);
    uint8_t *bit = dc_arena_alloc(arena, lat->node_count);
    dc_grid_placement *votes = dc_arena_alloc_array(arena, lat->node_count, sizeof *votes);
    if (table == NULL || bit == NULL || votes == NULL || dc_coded_table_build(table, tg->cols, tg->rows) != 0) {
        dc_arena_release(arena, mark);
        return DC_GRID_CODED_E_ARENA;
    }
    int64_t rq2 = ((int64_t)tg->diameter_um * tg->diameter_um << 16) / ((int64_t)tg->pitch_um * tg->pitch_um);
    for (uint32_t i = 0; i < lat->node_count; i++) {
        bit[i] = classify(lat, i, rq2);
        info->classified += bit[i] != UNREAD;
    }

    /* Under strong foreshortening a lattice can grow on a sheared basis (a
     * diagonal neighbour taken for an axis one); its windows are then read
     * along unsheared coordinates u = shears[g]^-1 (s, t), for each g. The
     * shear whose windows agree most is the lattice's; a rival shear (see
     * RIVAL_SHARE) makes the lattice ambiguous. */
    uint32_t nv = 0, best_n = 0, rival_n = 0;
    dc_grid_placement p = {0, 0, 0};
    for (int32_t g = 0; g < SHEARS; g++) {
        const int8_t *h = shears[g];
        /* inverse of a unit shear: negate the off-diagonal entry */
        int32_t i01 = -h[1], i10 = -h[2];
        int32_t cs[4] = {lat->smin, lat->smax, lat->smin, lat->smax}, ct[4] = {lat->tmin, lat->tmin, lat->tmax, lat->tmax};
        int32_t amin = INT32_MAX, amax = INT32_MIN, bmin = INT32_MAX, bmax = INT32_MIN;
        for (int k = 0; k < 4; k++) {
            int32_t a = cs[k] + i01 * ct[k], b = i10 * cs[k] + ct[k];
            amin = a < amin ? a : amin;
            amax = a > amax ? a : amax;
            bmin = b < bmin ? b : bmin;
            bmax = b > bmax ? b : bmax;
        }
        uint32_t n = 0, windows = 0, matched = 0;
        for (int32_t a0 = amin; a0 + 3 <= amax; a0++)
            for (int32_t b0 = bmin; b0 + 3 <= bmax; b0++) {
                uint32_t w = 0;
                int complete = 1;
                for (int32_t i = 0; i < 4 && complete; i++)
                    for (int32_t j = 0; j < 4 && complete; j++) {
                        int32_t ua = a0 + j, ub = b0 + i;
                        int32_t node = dc_grid_cell(lat, h[0] * ua + h[1] * ub, h[2] * ua + h[3] * ub);
                        if (node < 0 || bit[node] == UNREAD)
                            complete = 0;
                        else
                            w |= (uint32_t)bit[node] << (4 * i + j);
                    }
                if (!complete)
                    continue;
                windows++;
                int32_t r0, c0, rot;
                if (!dc_coded_table_find(table, (uint16_t)w, &r0, &c0, &rot))
                    continue;
                matched++;
                if (n < lat->node_count)
                    votes[n++] = window_placement(g, a0, b0, r0, c0, rot);
            }
        /* the placement most windows vote for; any other vote contradicts it */
        uint32_t top = 0, top_n = 0;
        for (uint32_t x = 0; x < n; x++) {
            uint32_t c = 0;
            for (uint32_t y = 0; y < n; y++)
                c += same_placement(&votes[x], &votes[y]);
            if (c > top_n) {
                top_n = c;
                top = x;
            }
        }
        if (top_n > best_n) {
            rival_n = best_n;
            best_n = top_n;
            nv = n;
            p = votes[top];
            info->windows = windows;
            info->matched = matched;
            info->shear = (uint32_t)g;
            for (int k = 0; k < 4; k++)
                info->axes[k] = h[k];
        } else if (top_n > rival_n) {
            rival_n = top_n;
        }
    }
    info->agreeing = best_n;
    dc_grid_coded_status st = DC_GRID_CODED_OK;
    if (best_n < nv || (rival_n >= 2 && rival_n * RIVAL_SHARE >= best_n))
        st = DC_GRID_CODED_CONTRADICTED;
    else if (best_n < 2)
        st = DC_GRID_CODED_TOO_FEW;
    else if (!dc_grid_placement_inside(lat, tg, &p) || !dc_grid_placement_smooth(lat, tg, &p))
        st = DC_GRID_CODED_CONTRADICTED;
    if (st == DC_GRID_CODED_OK) {
        uint32_t placed = 0;
        int32_t rmin = INT32_MAX, rmax = INT32_MIN, cmin = INT32_MAX, cmax = INT32_MIN;
        for (int32_t r = 0; r < tg->rows; r++)
            for (int32_t c = 0; c < tg->cols; c++) {
                int32_t node = dc_grid_placed_node(lat, tg, &p, r, c);
                if (node < 0)
                    continue;
                placed++;
                rmin = r < rmin ? r : rmin;
                rmax = r > rmax ? r : rmax;
                cmin = c < cmin ? c : cmin;
                cmax = c > cmax ? c : cmax;
                if (bit[node] != UNREAD && bit[node] != dc_coded_bit(tg->cols, tg->rows, r, c))
                    info->mismatched++;
            }
        if (info->mismatched > 1 && info->mismatched * MISMATCH_SHARE > info->classified)
            st = DC_GRID_CODED_CONTRADICTED;
        else if (placed < DC_GRID_CODED_MIN_DOTS || rmax - rmin < DC_GRID_CODED_MIN_SPAN ||
                 cmax - cmin < DC_GRID_CODED_MIN_SPAN)
            st = DC_GRID_CODED_TOO_FEW;
    }
    dc_arena_release(arena, mark);
    if (st == DC_GRID_CODED_OK)
        *out = p;
    return st;
}
