#include "firmware/vision/grid_lattice.h"

#include "common/fixed.h"

/* Acceptance tolerances, as integer ratios (see grid.h for the method). */
#define SEED_SIZE_RATIO_NUM 2 /* seed neighbours: size within 2x */
#define SEED_SIZE_RATIO_DEN 1
#define GROW_SIZE_RATIO_NUM 5 /* growth: size within 2.5x, so a marker (2x) joins */
#define GROW_SIZE_RATIO_DEN 2
#define GROW_CONTRAST_RATIO 3   /* contrast within 3x (uneven light) */
#define SEED_OPPOSITE_PCT 25    /* |v_a + v_b| < 25 % of |v_a| for an opposite pair */
#define SEED_MIN_SINE_PCT 35    /* the two axes at least ~20 degrees apart */
/* Accept within this share of the step from the prediction; tighter for
 * the better predictors (see predict_step), which keeps clutter beside the
 * board from extending the lattice. */
#define GROW_TOLERANCE_EXTRAPOLATED_PCT 25
#define GROW_TOLERANCE_PARALLEL_PCT 30
#define GROW_TOLERANCE_BASIS_PCT 40

static size_t align16(size_t n) { return (n + 15u) & ~(size_t)15u; }

size_t dc_grid_lattice_bytes(uint32_t count, int32_t half)
{
    size_t side = (size_t)(2 * half + 1);
    return align16((size_t)count * sizeof(int32_t)) * 2 + align16(side * side * sizeof(int32_t)) +
           align16((size_t)count * sizeof(dc_grid_node)) + 64;
}

/* Heap sort of blob indices by u: no recursion, no extra memory. */
static void sift_down(int32_t *idx, const dc_blob *b, uint32_t start, uint32_t n)
{
    uint32_t root = start;
    for (;;) {
        uint32_t child = 2 * root + 1;
        if (child >= n)
            return;
        if (child + 1 < n && b[idx[child + 1]].u > b[idx[child]].u)
            child++;
        if (b[idx[root]].u >= b[idx[child]].u)
            return;
        int32_t tmp = idx[root];
        idx[root] = idx[child];
        idx[child] = tmp;
        root = child;
    }
}

static void sort_by_u(int32_t *idx, const dc_blob *b, uint32_t n)
{
    for (uint32_t i = n / 2; i-- > 0;)
        sift_down(idx, b, i, n);
    for (uint32_t end = n; end-- > 1;) {
        int32_t tmp = idx[0];
        idx[0] = idx[end];
        idx[end] = tmp;
        sift_down(idx, b, 0, end);
    }
}

int dc_grid_lattice_init(dc_grid_lattice *lat, const dc_blob *blobs, uint32_t count, int32_t half,
                         dc_arena *arena)
{
    size_t side = (size_t)(2 * half + 1);
    lat->blobs = blobs;
    lat->count = count;
    lat->half = half;
    lat->side = (int32_t)side;
    lat->node_count = 0;
    lat->max_nodes = count;
    lat->lattice_id = 0;
    lat->order = dc_arena_alloc_array(arena, count ? count : 1, sizeof(int32_t));
    lat->stamp = dc_arena_alloc_array(arena, count ? count : 1, sizeof(int32_t));
    lat->cells = dc_arena_alloc_array(arena, side * side, sizeof(int32_t));
    lat->nodes = dc_arena_alloc_array(arena, count ? count : 1, sizeof(dc_grid_node));
    if (!lat->order || !lat->stamp || !lat->cells || !lat->nodes)
        return -1;
    for (uint32_t i = 0; i < count; i++) {
        lat->order[i] = (int32_t)i;
        lat->stamp[i] = 0;
    }
    for (size_t i = 0; i < side * side; i++)
        lat->cells[i] = -1;
    sort_by_u(lat->order, blobs, count);
    return 0;
}

/* First position in order whose u >= u0. */
static uint32_t lower_bound_u(const dc_grid_lattice *lat, int64_t u0)
{
    uint32_t lo = 0, hi = lat->count;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (lat->blobs[lat->order[mid]].u < u0)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

static int ratio_within(int64_t a, int64_t b, int64_t num, int64_t den)
{
    if (a <= 0 || b <= 0)
        return 0;
    return a * den <= b * num && b * den <= a * num;
}

static int64_t sq(int64_t x) { return x * x; }

/* Vector length in Q16.16 px from Q16.16 components. */
static int64_t vec_len(int64_t u, int64_t v) { return (int64_t)dc_isqrt64((uint64_t)(sq(u) + sq(v))); }

/* The seed_k nearest size-compatible neighbours of blob, nearest first;
 * returns how many were found. */
#define SEED_K 8
static int nearest_neighbours(const dc_grid_lattice *lat, int32_t blob, int32_t best[SEED_K])
{
    const dc_blob *c = &lat->blobs[blob];
    int64_t size = dc_grid_blob_size(c);
    int64_t best_d2[SEED_K];
    int found = 0;
    uint32_t start = lower_bound_u(lat, c->u);
    /* Scan outwards in u until the u gap alone exceeds the k-th distance. */
    for (int dir = 0; dir < 2; dir++) {
        int64_t pos = dir == 0 ? (int64_t)start : (int64_t)start - 1;
        for (; pos >= 0 && pos < (int64_t)lat->count; pos += dir == 0 ? 1 : -1) {
            int32_t j = lat->order[pos];
            const dc_blob *o = &lat->blobs[j];
            int64_t du = (int64_t)o->u - c->u, dv = (int64_t)o->v - c->v;
            if (found == SEED_K && sq(du) > best_d2[SEED_K - 1])
                break;
            if (j == blob || !ratio_within(size, dc_grid_blob_size(o), SEED_SIZE_RATIO_NUM, SEED_SIZE_RATIO_DEN))
                continue;
            int64_t d2 = sq(du) + sq(dv);
            if (d2 == 0 || (found == SEED_K && d2 >= best_d2[SEED_K - 1]))
                continue;
            int k = found < SEED_K ? found++ : SEED_K - 1;
            while (k > 0 && best_d2[k - 1] > d2) {
                best_d2[k] = best_d2[k - 1];
                best[k] = best[k - 1];
                k--;
            }
            best_d2[k] = d2;
            best[k] = j;
        }
    }
    return found;
}

/* Index of the neighbour (other than skip) most nearly opposite to v[a],
 * or -1 when none is within SEED_OPPOSITE_PCT of |v[a]|. */
static int opposite_of(const int64_t *vu, const int64_t *vv, int n, int a, int skip)
{
    int best = -1;
    int64_t best_e = sq(vec_len(vu[a], vv[a]) * SEED_OPPOSITE_PCT / 100);
    for (int k = 0; k < n; k++) {
        if (k == a || k == skip)
            continue;
        int64_t e = sq(vu[a] + vu[k]) + sq(vv[a] + vv[k]);
        if (e <= best_e) {
            best_e = e;
            best = k;
        }
    }
    return best;
}

/* |sin| of the angle between two vectors above SEED_MIN_SINE_PCT. */
static int not_collinear(int64_t au, int64_t av, int64_t bu, int64_t bv)
{
    int64_t cross = au * bv - av * bu;
    int64_t la = vec_len(au, av), lb = vec_len(bu, bv);
    if (cross < 0)
        cross = -cross;
    return la > 0 && lb > 0 && cross * 100 > SEED_MIN_SINE_PCT * la * lb;
}

int dc_grid_seed_basis(const dc_grid_lattice *lat, int32_t blob, dc_q16 basis[4])
{
    int32_t nb[SEED_K];
    int n = nearest_neighbours(lat, blob, nb);
    if (n < 4)
        return 0;
    const dc_blob *c = &lat->blobs[blob];
    int64_t vu[SEED_K], vv[SEED_K];
    for (int k = 0; k < n; k++) {
        vu[k] = (int64_t)lat->blobs[nb[k]].u - c->u;
        vv[k] = (int64_t)lat->blobs[nb[k]].v - c->v;
    }
    /* First axis: the nearest neighbour and its opposite. Second axis: the
     * nearest neighbour off that line that has an opposite too (under strong
     * foreshortening the second dot along the first axis can come before
     * it). */
    int p0 = opposite_of(vu, vv, n, 0, -1);
    if (p0 < 0)
        return 0;
    int64_t su = (vu[0] - vu[p0]) / 2, sv = (vv[0] - vv[p0]) / 2;
    int64_t tu = 0, tv = 0;
    int have_t = 0;
    for (int k = 1; k < n && !have_t; k++) {
        if (k == p0 || !not_collinear(su, sv, vu[k], vv[k]))
            continue;
        int pk = opposite_of(vu, vv, n, k, p0);
        if (pk < 0 || pk == 0)
            continue;
        tu = (vu[k] - vu[pk]) / 2;
        tv = (vv[k] - vv[pk]) / 2;
        have_t = 1;
    }
    if (!have_t)
        return 0;
    if (su * tv - sv * tu < 0) { /* make (e_s, e_t) right-handed in the image */
        tu = -tu;
        tv = -tv;
    }
    basis[0] = (dc_q16)su;
    basis[1] = (dc_q16)sv;
    basis[2] = (dc_q16)tu;
    basis[3] = (dc_q16)tv;
    return 1;
}

static void cell_set(dc_grid_lattice *lat, int32_t s, int32_t t, int32_t node)
{
    lat->cells[(s + lat->half) * lat->side + (t + lat->half)] = node;
}

static int in_window(const dc_grid_lattice *lat, int32_t s, int32_t t)
{
    return s >= -lat->half && s <= lat->half && t >= -lat->half && t <= lat->half;
}

/* The candidate best matching the prediction (pu, pv) within radius and
 * compatible with ref, not yet in the current lattice; -1 if none. The cost
 * adds the squared distance (in units of radius) and the squared relative
 * size difference, so a dot of the neighbours' size wins over clutter that
 * happens to lie a little nearer. */
static int32_t find_near(const dc_grid_lattice *lat, int64_t pu, int64_t pv, int64_t radius, const dc_blob *ref)
{
    int64_t ref_size = dc_grid_blob_size(ref);
    int64_t r2 = sq(radius);
    int64_t best_cost = INT64_MAX;
    int32_t best = -1;
    if (r2 == 0)
        return -1;
    for (uint32_t pos = lower_bound_u(lat, pu - radius); pos < lat->count; pos++) {
        int32_t j = lat->order[pos];
        const dc_blob *o = &lat->blobs[j];
        if (o->u > pu + radius)
            break;
        int64_t d2 = sq(o->u - pu) + sq(o->v - pv);
        if (d2 > r2 || lat->stamp[j] == lat->lattice_id)
            continue;
        int64_t size = dc_grid_blob_size(o);
        if (!ratio_within(ref_size, size, GROW_SIZE_RATIO_NUM, GROW_SIZE_RATIO_DEN))
            continue;
        if (!ratio_within(ref->contrast, o->contrast, GROW_CONTRAST_RATIO, 1))
            continue;
        /* both terms in Q16: d2 / r2 and ((larger - smaller) / smaller)^2 */
        int64_t lo = size < ref_size ? size : ref_size, hi = size < ref_size ? ref_size : size;
        int64_t rel = (int64_t)dc_q16_ratio(hi - lo, lo);
        int64_t cost = (int64_t)dc_q16_ratio(d2 >> 8, r2 >> 8 ? r2 >> 8 : 1) + ((rel * rel) >> 16);
        if (cost < best_cost) {
            best_cost = cost;
            best = j;
        }
    }
    return best;
}

/* Step vector along the lattice axis (ds, dt) at (s, t), measured from the
 * neighbours already present, else from the fallback node's basis. */
static void axis_step(const dc_grid_lattice *lat, int32_t s, int32_t t, int32_t ds, int32_t dt,
                      const dc_grid_node *fallback, int64_t *u, int64_t *v)
{
    const dc_blob *here = &lat->blobs[lat->nodes[dc_grid_cell(lat, s, t)].blob];
    int32_t fwd = dc_grid_cell(lat, s + ds, t + dt);
    int32_t back = dc_grid_cell(lat, s - ds, t - dt);
    if (fwd >= 0) {
        const dc_blob *f = &lat->blobs[lat->nodes[fwd].blob];
        *u = (int64_t)f->u - here->u;
        *v = (int64_t)f->v - here->v;
    } else if (back >= 0) {
        const dc_blob *b = &lat->blobs[lat->nodes[back].blob];
        *u = (int64_t)here->u - b->u;
        *v = (int64_t)here->v - b->v;
    } else {
        *u = ds ? (int64_t)ds * fallback->es_u : (int64_t)dt * fallback->et_u;
        *v = ds ? (int64_t)ds * fallback->es_v : (int64_t)dt * fallback->et_v;
    }
}

static void lattice_clear(dc_grid_lattice *lat)
{
    for (uint32_t i = 0; i < lat->node_count; i++)
        cell_set(lat, lat->nodes[i].s, lat->nodes[i].t, -1);
    lat->node_count = 0;
}

static void lattice_add(dc_grid_lattice *lat, int32_t blob, int32_t s, int32_t t, const dc_grid_node *from)
{
    dc_grid_node *n = &lat->nodes[lat->node_count];
    n->blob = blob;
    n->s = (int16_t)s;
    n->t = (int16_t)t;
    cell_set(lat, s, t, (int32_t)lat->node_count);
    lat->stamp[blob] = lat->lattice_id;
    lat->node_count++;
    int64_t u, v;
    axis_step(lat, s, t, 1, 0, from, &u, &v);
    n->es_u = dc_sat32(u);
    n->es_v = dc_sat32(v);
    axis_step(lat, s, t, 0, 1, from, &u, &v);
    n->et_u = dc_sat32(u);
    n->et_v = dc_sat32(v);
    if (s < lat->smin)
        lat->smin = s;
    if (s > lat->smax)
        lat->smax = s;
    if (t < lat->tmin)
        lat->tmin = t;
    if (t > lat->tmax)
        lat->tmax = t;
}

/* Image step from node n to its lattice neighbour (n.s + ds, n.t + dt), best
 * source first: the step from the node behind n (extrapolation bends with
 * perspective and distortion); the parallel step of a side neighbour pair
 * (the parallelogram rule); n's own step vectors. */
static int predict_step(const dc_grid_lattice *lat, const dc_grid_node *n, int32_t ds, int32_t dt, int64_t *su,
                        int64_t *sv, int32_t *tolerance_pct)
{
    const dc_blob *here = &lat->blobs[n->blob];
    int32_t back = dc_grid_cell(lat, n->s - ds, n->t - dt);
    if (back >= 0) {
        const dc_blob *b = &lat->blobs[lat->nodes[back].blob];
        *su = (int64_t)here->u - b->u;
        *sv = (int64_t)here->v - b->v;
        *tolerance_pct = GROW_TOLERANCE_EXTRAPOLATED_PCT;
        return 1;
    }
    for (int side = -1; side <= 1; side += 2) {
        /* the side direction is perpendicular to (ds, dt) in lattice terms */
        int32_t ps = n->s + side * dt, pt = n->t + side * ds;
        int32_t a = dc_grid_cell(lat, ps, pt), b = dc_grid_cell(lat, ps + ds, pt + dt);
        if (a >= 0 && b >= 0) {
            const dc_blob *ba = &lat->blobs[lat->nodes[a].blob], *bb = &lat->blobs[lat->nodes[b].blob];
            *su = (int64_t)bb->u - ba->u;
            *sv = (int64_t)bb->v - ba->v;
            *tolerance_pct = GROW_TOLERANCE_PARALLEL_PCT;
            return 1;
        }
    }
    *su = ds ? (int64_t)ds * n->es_u : (int64_t)dt * n->et_u;
    *sv = ds ? (int64_t)ds * n->es_v : (int64_t)dt * n->et_v;
    *tolerance_pct = GROW_TOLERANCE_BASIS_PCT;
    return *su != 0 || *sv != 0;
}

#define REFINE_OFF_PCT 12   /* a node this far (share of the step) from its neighbours' midpoint is suspect */
#define REFINE_SEARCH_PCT 25 /* where a better candidate is looked for */

/* Midpoint of the two lattice neighbours of (s, t) along (ds, dt) and half
 * their distance; 0 when one of them is missing. */
static int neighbour_midpoint(const dc_grid_lattice *lat, int32_t s, int32_t t, int32_t ds, int32_t dt,
                              int64_t *mu, int64_t *mv, int64_t *half_step, int32_t *ref)
{
    int32_t a = dc_grid_cell(lat, s - ds, t - dt), b = dc_grid_cell(lat, s + ds, t + dt);
    if (a < 0 || b < 0)
        return 0;
    const dc_blob *ba = &lat->blobs[lat->nodes[a].blob], *bb = &lat->blobs[lat->nodes[b].blob];
    *mu = ((int64_t)ba->u + bb->u) / 2;
    *mv = ((int64_t)ba->v + bb->v) / 2;
    *half_step = vec_len((int64_t)bb->u - ba->u, (int64_t)bb->v - ba->v) / 2;
    *ref = a;
    return 1;
}

/* Second look once the lattice stands: between two neighbours the true dot
 * sits very near their midpoint, a far better prediction than growth had.
 * A node far from it is replaced by a candidate nearer to it, and an empty
 * cell between two nodes is filled from it. */
static void lattice_refine(dc_grid_lattice *lat)
{
    uint32_t grown = lat->node_count;
    for (uint32_t i = 0; i < grown; i++) {
        for (int axis = 0; axis < 2; axis++) {
            dc_grid_node *n = &lat->nodes[i];
            int64_t mu, mv, half;
            int32_t ref;
            if (!neighbour_midpoint(lat, n->s, n->t, axis == 0, axis == 1, &mu, &mv, &half, &ref))
                continue;
            const dc_blob *cur = &lat->blobs[n->blob];
            int64_t off2 = sq(cur->u - mu) + sq(cur->v - mv);
            if (off2 <= sq(half * REFINE_OFF_PCT / 100))
                continue;
            int32_t j = find_near(lat, mu, mv, half * REFINE_SEARCH_PCT / 100, &lat->blobs[lat->nodes[ref].blob]);
            if (j < 0 || sq(lat->blobs[j].u - mu) + sq(lat->blobs[j].v - mv) >= off2)
                continue;
            lat->stamp[n->blob] = 0;
            lat->stamp[j] = lat->lattice_id;
            n->blob = j;
        }
    }
    for (int32_t s = lat->smin; s <= lat->smax; s++)
        for (int32_t t = lat->tmin; t <= lat->tmax; t++) {
            if (dc_grid_cell(lat, s, t) >= 0 || lat->node_count >= lat->max_nodes)
                continue;
            for (int axis = 0; axis < 2; axis++) {
                int64_t mu, mv, half;
                int32_t ref;
                if (!neighbour_midpoint(lat, s, t, axis == 0, axis == 1, &mu, &mv, &half, &ref))
                    continue;
                int32_t j = find_near(lat, mu, mv, half * REFINE_SEARCH_PCT / 100, &lat->blobs[lat->nodes[ref].blob]);
                if (j >= 0) {
                    lattice_add(lat, j, s, t, &lat->nodes[ref]);
                    break;
                }
            }
        }
}

#define FILL_TOLERANCE_PCT 25 /* as growth's extrapolation */

int dc_grid_lattice_fill(dc_grid_lattice *lat, int32_t s, int32_t t, const int8_t m[4])
{
    /* the two axes first, then the diagonals: a corner dot cut off from the
     * lattice by its two missing neighbours is still on its diagonal */
    static const int8_t dirs[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, -1}, {1, -1}, {-1, 1}};
    if (!in_window(lat, s, t) || dc_grid_cell(lat, s, t) >= 0 || lat->node_count >= lat->max_nodes)
        return 0;
    for (int d = 0; d < 8; d++) {
        int32_t ds = m[0] * dirs[d][0] + m[1] * dirs[d][1], dt = m[2] * dirs[d][0] + m[3] * dirs[d][1];
        int32_t a = dc_grid_cell(lat, s + ds, t + dt);
        int32_t b = dc_grid_cell(lat, s + 2 * ds, t + 2 * dt);
        if (a < 0 || b < 0)
            continue;
        const dc_blob *ba = &lat->blobs[lat->nodes[a].blob], *bb = &lat->blobs[lat->nodes[b].blob];
        int64_t su = (int64_t)ba->u - bb->u, sv = (int64_t)ba->v - bb->v;
        int32_t j = find_near(lat, ba->u + su, ba->v + sv, vec_len(su, sv) * FILL_TOLERANCE_PCT / 100, ba);
        if (j >= 0) {
            lattice_add(lat, j, s, t, &lat->nodes[a]);
            return 1;
        }
    }
    return 0;
}

uint32_t dc_grid_lattice_grow(dc_grid_lattice *lat, int32_t seed, const dc_q16 basis[4])
{
    static const int8_t dirs[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
    lattice_clear(lat);
    lat->lattice_id++;
    lat->smin = lat->smax = lat->tmin = lat->tmax = 0;
    dc_grid_node seed_node = {seed, 0, 0, basis[0], basis[1], basis[2], basis[3]};
    lattice_add(lat, seed, 0, 0, &seed_node);
    lat->nodes[0] = seed_node;

    for (uint32_t q = 0; q < lat->node_count && lat->node_count < lat->max_nodes; q++) {
        for (int d = 0; d < 4 && lat->node_count < lat->max_nodes; d++) {
            const dc_grid_node *n = &lat->nodes[q];
            int32_t ds = dirs[d][0], dt = dirs[d][1];
            int32_t s = n->s + ds, t = n->t + dt;
            if (!in_window(lat, s, t) || dc_grid_cell(lat, s, t) >= 0)
                continue;
            const dc_blob *here = &lat->blobs[n->blob];
            int64_t su, sv;
            int32_t tolerance_pct;
            if (!predict_step(lat, n, ds, dt, &su, &sv, &tolerance_pct))
                continue;
            int64_t radius = vec_len(su, sv) * tolerance_pct / 100;
            int32_t j = find_near(lat, here->u + su, here->v + sv, radius, here);
            if (j >= 0)
                lattice_add(lat, j, s, t, n);
        }
    }
    lattice_refine(lat);
    return lat->node_count;
}
