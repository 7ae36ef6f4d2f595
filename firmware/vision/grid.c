#include "firmware/vision/grid.h"

#include "common/fixed.h"
#include "common/image.h"
#include "firmware/vision/grid_coded.h"
#include "firmware/vision/grid_lattice.h"
#include "firmware/vision/grid_place.h"

#define MAX_LATTICES 256   /* seeds grown per frame at most */
#define WORK_PER_DOT 32    /* lattice nodes grown per frame at most, per board dot (dense clutter) */
#define MAX_PLACEMENTS 8   /* full-board placements kept for orientation */
#define MAX_PARTIAL_PLACEMENTS 64
#define MARKER_AREA_NUM 8  /* marker: area >= 1.6x the mean of its neighbours */
#define MARKER_AREA_DEN 5
#define PARTIAL_MIN_NODES 6
#define COVERING_MAX_MISSING 3     /* a plain board missing this many dots (or 1/8 of them) is still placed */
#define COVERING_MISSING_SHARE 8
#define RETRY_SEEDS 3

static int64_t blob_area(const dc_blob *b) { return (int64_t)b->major * b->minor; }

/* 1 when board dot (0, 0) under p is clearly larger than its neighbours
 * (the diagonal one when both of them are missing, as under a clip). */
static int marker_at_origin(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p)
{
    int32_t m = dc_grid_placed_node(lat, tg, p, 0, 0);
    if (m < 0)
        return 0;
    int64_t sum = 0, n = 0;
    int32_t nb[3] = {dc_grid_placed_node(lat, tg, p, 0, 1), dc_grid_placed_node(lat, tg, p, 1, 0), -1};
    if (nb[0] < 0 && nb[1] < 0)
        nb[2] = dc_grid_placed_node(lat, tg, p, 1, 1);
    for (int k = 0; k < 3; k++)
        if (nb[k] >= 0) {
            sum += blob_area(&lat->blobs[lat->nodes[nb[k]].blob]) >> 8;
            n++;
        }
    if (n == 0)
        return 0;
    int64_t area = blob_area(&lat->blobs[lat->nodes[m].blob]) >> 8;
    return area * MARKER_AREA_DEN * n >= sum * MARKER_AREA_NUM;
}

/* Image directions of the board's +X and +Y under p, summed over adjacent
 * pairs present in the lattice (Q16.16 px, may be large). */
static void board_axes(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p, int64_t axes[4])
{
    axes[0] = axes[1] = axes[2] = axes[3] = 0;
    for (int32_t r = 0; r < tg->rows; r++)
        for (int32_t c = 0; c < tg->cols; c++) {
            int32_t a = dc_grid_placed_node(lat, tg, p, r, c);
            if (a < 0)
                continue;
            const dc_blob *ba = &lat->blobs[lat->nodes[a].blob];
            int32_t x = c + 1 < tg->cols ? dc_grid_placed_node(lat, tg, p, r, c + 1) : -1;
            int32_t y = r + 1 < tg->rows ? dc_grid_placed_node(lat, tg, p, r + 1, c) : -1;
            if (x >= 0) {
                axes[0] += (int64_t)lat->blobs[lat->nodes[x].blob].u - ba->u;
                axes[1] += (int64_t)lat->blobs[lat->nodes[x].blob].v - ba->v;
            }
            if (y >= 0) {
                axes[2] += (int64_t)lat->blobs[lat->nodes[y].blob].u - ba->u;
                axes[3] += (int64_t)lat->blobs[lat->nodes[y].blob].v - ba->v;
            }
        }
}

/* (u, v) . (du, dv) / |(u, v)| in Q16.16, for a small direction (du, dv). */
static int64_t axis_cosine(int64_t u, int64_t v, int32_t du, int32_t dv)
{
    while (u > (1 << 29) || u < -(1 << 29) || v > (1 << 29) || v < -(1 << 29)) {
        u /= 2;
        v /= 2;
    }
    int64_t len = (int64_t)dc_isqrt64((uint64_t)(u * u + v * v));
    if (len == 0)
        return -2 * DC_Q16_ONE;
    return dc_q16_ratio(u * du + v * dv, len);
}

/* Convention for boards whose symmetry leaves the orientation open: the
 * placement whose +X points most along the preferred direction, +Y (its
 * right-handed partner) along that direction turned by 90 degrees. A square
 * board (four choices) prefers +X along +u: the tie falls at 45 degrees of
 * roll. A rectangular board (two choices, a half turn apart) prefers +X
 * along the (+u, +v) diagonal: upright views come out with row 0 on top and
 * col 0 on the left, and the tie falls at -45 / 135 degrees of roll rather
 * than at the common portrait pose (90 degrees, which comes out with +X
 * down the image). */
static int64_t upright_score(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p)
{
    int64_t ax[4];
    board_axes(lat, tg, p, ax);
    int square = tg->kind == DC_GRID_SYMMETRIC && tg->cols == tg->rows;
    if (square)
        return axis_cosine(ax[0], ax[1], 1, 0) + axis_cosine(ax[2], ax[3], 0, 1);
    return axis_cosine(ax[0], ax[1], 1, 1) + axis_cosine(ax[2], ax[3], -1, 1);
}

/* Right-handed in the image (u right, v down): never emit a mirror. */
static int right_handed(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p)
{
    int64_t ax[4];
    board_axes(lat, tg, p, ax);
    for (int k = 0; k < 4; k++)
        ax[k] >>= 16;
    return ax[0] * ax[3] - ax[1] * ax[2] > 0;
}

/* Picks one dc_grid_placement among n; returns its index or -1 (ambiguous). A
 * marker board needs exactly one dc_grid_placement with the marker at the origin.
 * Otherwise two placements with the same matrix (or shear) mean the lattice's
 * place on the board is unknown; placements that differ only by rotation are the
 * board's own symmetry, broken by the upright convention. */
static int choose_placement(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *pl, uint32_t n)
{
    int best = -1;
    if (tg->has_marker) {
        for (uint32_t i = 0; i < n; i++)
            if (marker_at_origin(lat, tg, &pl[i])) {
                if (best >= 0)
                    return -1;
                best = (int)i;
            }
        return best;
    }
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t j = i + 1; j < n; j++)
            if (pl[i].m == pl[j].m || pl[i].m / 4 != pl[j].m / 4) /* same matrix, or sheared differently */
                return -1;
    int64_t best_score = INT64_MIN;
    for (uint32_t i = 0; i < n; i++) {
        int64_t score = upright_score(lat, tg, &pl[i]);
        if (score > best_score) {
            best_score = score;
            best = (int)i;
        }
    }
    return best;
}

static uint32_t emit(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p,
                     int32_t *board_to_blob)
{
    uint32_t matched = 0;
    for (int32_t r = 0; r < tg->rows; r++)
        for (int32_t c = 0; c < tg->cols; c++) {
            int32_t node = dc_grid_placed_node(lat, tg, p, r, c);
            board_to_blob[r * tg->cols + c] = node >= 0 ? lat->nodes[node].blob : -1;
            matched += node >= 0;
        }
    return matched;
}

size_t dc_grid_arena_bytes(uint32_t count, const dc_target *target)
{
    if (target == NULL || dc_target_validate(target) != 0)
        return 0;
    size_t n = dc_grid_lattice_bytes(count, (int32_t)target->cols + target->rows + 2);
    return target->coded ? n + dc_grid_coded_bytes(count) : n;
}

/* Candidates inside the largest frame with positive sizes: the lattice's
 * int64 arithmetic relies on coordinates below 2^29 in Q16.16. */
static int blobs_valid(const dc_blob *blobs, uint32_t count)
{
    const int32_t lim = (int32_t)DC_IMAGE_MAX_WIDTH << DC_Q16_SHIFT;
    for (uint32_t i = 0; i < count; i++) {
        const dc_blob *b = &blobs[i];
        if (b->u < -lim || b->u > lim || b->v < -lim || b->v > lim || b->major <= 0 || b->minor <= 0 ||
            b->major > lim || b->minor > lim)
            return 0;
    }
    return 1;
}

/* 1 when code is the window table of the coded board target. */
static int code_of(const dc_target *target, const dc_coded_table *code)
{
    uint32_t windows = (uint32_t)(target->cols - (DC_CODED_WINDOW - 1)) * (target->rows - (DC_CODED_WINDOW - 1));
    return code != NULL && code->cols == target->cols && code->rows == target->rows && code->count == 4 * windows;
}

static dc_grid_status finish(dc_grid_result *res, dc_grid_status st)
{
    res->status = st;
    return st;
}

/* The basis (e_1, e_2) = (a0 e_s + a2 e_t, a1 e_s + a3 e_t), in place. */
static void sheared_basis(dc_q16 basis[4], const int8_t a[4])
{
    int64_t su = basis[0], sv = basis[1], tu = basis[2], tv = basis[3];
    basis[0] = dc_sat32(a[0] * su + a[2] * tu);
    basis[1] = dc_sat32(a[0] * sv + a[2] * tv);
    basis[2] = dc_sat32(a[1] * su + a[3] * tu);
    basis[3] = dc_sat32(a[1] * sv + a[3] * tv);
}

/* A coded board: every lattice grown from a fresh seed is located by its
 * code (grid_coded.h); the one that places most dots wins, and a lattice
 * that covers the whole board ends the search. A lattice the code
 * contradicts makes the frame AMBIGUOUS unless another one is placed. */
static dc_grid_status coded_order(dc_grid_lattice *lat, const dc_target *target, const dc_coded_table *code,
                                  int allow_partial, dc_arena *arena, int32_t *board_to_blob, dc_grid_result *res)
{
    uint32_t total = dc_target_dot_count(target);
    dc_grid_status st = DC_GRID_NO_GRID;
    int32_t best_seed = -1;
    dc_q16 best_basis[4] = {0, 0, 0, 0};
    uint32_t best_nodes = 0;
    uint64_t work = 0, budget = (uint64_t)WORK_PER_DOT * total + 1024;
    for (uint32_t pos = 0; pos < lat->count && res->lattices < MAX_LATTICES && work < budget; pos++) {
        int32_t seed = lat->order[pos];
        dc_q16 basis[4];
        if (lat->stamp[seed] != 0 || !dc_grid_seed_basis(lat, seed, basis))
            continue;
        uint32_t nodes = dc_grid_lattice_grow(lat, seed, basis);
        res->lattices++;
        work += nodes;
        if (nodes > res->largest_lattice)
            res->largest_lattice = nodes;
        if ((nodes < DC_GRID_CODED_MIN_DOTS && nodes < total) || nodes <= best_nodes)
            continue;
        dc_grid_placement p;
        dc_grid_coded_info info;
        dc_grid_coded_status cs = dc_grid_coded_place(lat, target, code, arena, &p, NULL, &info);
        if ((cs == DC_GRID_CODED_CONTRADICTED || cs == DC_GRID_CODED_TOO_FEW) && info.shear != 0 &&
            info.agreeing >= 2) {
            /* grown on a sheared basis (a diagonal nearer than an axis step),
             * which bends less well with perspective: regrow along the board's
             * own axes, which the windows told */
            sheared_basis(basis, info.axes);
            nodes = dc_grid_lattice_grow(lat, seed, basis);
            work += nodes;
            cs = dc_grid_coded_place(lat, target, code, arena, &p, NULL, &info);
        }
        if (cs == DC_GRID_CODED_E_ARENA)
            return DC_GRID_E_ARENA;
        if (cs == DC_GRID_CODED_CONTRADICTED && best_seed < 0)
            st = DC_GRID_AMBIGUOUS;
        if (cs != DC_GRID_CODED_OK)
            continue;
        best_seed = seed;
        best_nodes = nodes;
        for (int k = 0; k < 4; k++)
            best_basis[k] = basis[k];
        if (nodes >= total)
            break;
    }
    if (best_seed < 0)
        return st;
    /* growth is deterministic: regrowing the winner gives the same lattice */
    dc_grid_lattice_grow(lat, best_seed, best_basis);
    dc_grid_placement p;
    uint8_t *keep = dc_arena_alloc(arena, lat->node_count ? lat->node_count : 1);
    if (keep == NULL)
        return DC_GRID_E_ARENA;
    dc_grid_coded_info info;
    if (dc_grid_coded_place(lat, target, code, arena, &p, keep, &info) != DC_GRID_CODED_OK)
        return DC_GRID_NO_GRID;
    res->coded_read = info.classified;
    res->coded_misread = info.misread;
    res->coded_thin = info.thin;
    uint32_t matched = 0;
    for (int32_t r = 0; r < target->rows; r++)
        for (int32_t c = 0; c < target->cols; c++) {
            int32_t node = dc_grid_placed_node(lat, target, &p, r, c);
            int ok = node >= 0 && keep[node];
            board_to_blob[r * target->cols + c] = ok ? lat->nodes[node].blob : -1;
            matched += ok;
        }
    if (matched == total) {
        res->matched = matched;
        return DC_GRID_FOUND;
    }
    if (!allow_partial) {
        for (uint32_t k = 0; k < total; k++)
            board_to_blob[k] = -1;
        return DC_GRID_NO_GRID;
    }
    res->matched = matched;
    return DC_GRID_PARTIAL;
}

static uint32_t covering_max_missing(uint32_t total)
{
    uint32_t share = total / COVERING_MISSING_SHARE;
    return share > COVERING_MAX_MISSING ? share : COVERING_MAX_MISSING;
}

/* The board's empty cells under p get the candidates that sit where their
 * lattice neighbours put them; returns how many. */
static int fill_board(dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p)
{
    int filled = 0;
    for (int32_t r = 0; r < tg->rows; r++)
        for (int32_t c = 0; c < tg->cols; c++) {
            int32_t s, t;
            dc_grid_placed_cell(tg, p, r, c, &s, &t);
            filled += dc_grid_lattice_fill(lat, s, t, dc_grid_matrix(p->m));
        }
    return filled;
}

/* A plain board with a few dots missing: the lattice must reach every row
 * and column of the board (which leaves it one translation per rotation)
 * and the board's own orientation rule must pick one of the rotations that
 * remain. Before that the board's empty cells are filled where a candidate
 * sits at the predicted place (growth cannot reach a dot whose lattice
 * neighbours are all missing, a marker among them); the placements of one
 * shear class put the board on the same cells, so this does not depend on
 * the rotation still to be chosen, and the fills are dropped (the lattice
 * grown again) when they break the rows' smoothness. Growth is
 * deterministic, so a lattice grown again from seed and basis is placed
 * again the same way. Writes the placement to *out and returns 1; 0 when
 * the lattice does not reach every row and column; -1 when it does but the
 * placement is ambiguous. */
static int place_covering(dc_grid_lattice *lat, const dc_target *tg, int32_t seed, const dc_q16 basis[4],
                          dc_grid_placement *out)
{
    dc_grid_placement pl[MAX_PLACEMENTS];
    uint32_t n = dc_grid_find_covering_placements(lat, tg, pl, MAX_PLACEMENTS);
    if (n == 0)
        return 0;
    if (n > MAX_PLACEMENTS)
        return -1;
    for (uint32_t i = 1; i < n; i++)
        if (pl[i].m / 4 != pl[0].m / 4)
            return -1;
    if (fill_board(lat, tg, &pl[0]) > 0) {
        if (!dc_grid_placement_smooth(lat, tg, &pl[0]))
            dc_grid_lattice_grow(lat, seed, basis);
        n = dc_grid_find_covering_placements(lat, tg, pl, MAX_PLACEMENTS);
        if (n == 0 || n > MAX_PLACEMENTS)
            return -1;
    }
    int pick = choose_placement(lat, tg, pl, n);
    if (pick < 0 || !right_handed(lat, tg, &pl[pick]))
        return -1;
    *out = pl[pick];
    return 1;
}

dc_grid_status dc_grid_order(const dc_blob *blobs, uint32_t count, const dc_target *target,
                             const dc_coded_table *code, int allow_partial, dc_arena *arena, int32_t *board_to_blob,
                             dc_grid_result *res)
{
    dc_grid_result dummy;
    if (res == NULL)
        res = &dummy;
    res->matched = res->lattices = res->largest_lattice = 0;
    res->coded_read = res->coded_misread = res->coded_thin = 0;
    if (target == NULL || arena == NULL || board_to_blob == NULL || (blobs == NULL && count > 0) ||
        dc_target_validate(target) != 0 || (target->coded && !code_of(target, code)) ||
        (count > 0 && !blobs_valid(blobs, count)))
        return finish(res, DC_GRID_E_INPUT);
    uint32_t total = dc_target_dot_count(target);
    for (uint32_t k = 0; k < total; k++)
        board_to_blob[k] = -1;
    if (count < 2)
        return finish(res, DC_GRID_NO_GRID);

    size_t mark = dc_arena_mark(arena);
    dc_grid_lattice lat;
    if (dc_grid_lattice_init(&lat, blobs, count, (int32_t)target->cols + target->rows + 2, arena) != 0) {
        dc_arena_release(arena, mark);
        return finish(res, DC_GRID_E_ARENA);
    }

    /* A lattice much larger than the board is clutter (or several boards):
     * growing it further cannot help and would cost time. */
    uint32_t cap = 2 * total + 2 * ((uint32_t)target->cols + target->rows);
    if (cap < lat.max_nodes)
        lat.max_nodes = cap;
    if (target->coded) {
        dc_grid_status cst = coded_order(&lat, target, code, allow_partial, arena, board_to_blob, res);
        dc_arena_release(arena, mark);
        return finish(res, cst);
    }
    dc_grid_status st = DC_GRID_NO_GRID;
    int32_t largest_seed = -1;
    dc_q16 largest_basis[4] = {0, 0, 0, 0};
    /* Blobs already in a lattice do not seed again, so each board is grown
     * once; except that a lattice as large as the board that could not be
     * placed is regrown from up to RETRY_SEEDS of its own nodes far from its
     * seed, since growth order decides which of two close candidates wins. */
    int32_t *used = lat.stamp;
    /* the plain board with most dots that is placed though some are missing */
    int32_t cover_seed = -1;
    dc_q16 cover_basis[4] = {0, 0, 0, 0};
    uint32_t cover_nodes = 0;
    dc_grid_placement cover;
    int32_t retry[RETRY_SEEDS];
    int retries = 0, retried = 0;
    uint64_t work = 0, budget = (uint64_t)WORK_PER_DOT * total + 1024;
    for (uint32_t pos = 0; pos < count && res->lattices < MAX_LATTICES && work < budget;) {
        int32_t seed;
        int is_retry = retries > 0;
        if (is_retry) {
            seed = retry[--retries];
        } else {
            seed = lat.order[pos++];
            if (used[seed] != 0)
                continue;
        }
        dc_q16 basis[4];
        if (!dc_grid_seed_basis(&lat, seed, basis))
            continue;
        uint32_t nodes = dc_grid_lattice_grow(&lat, seed, basis);
        res->lattices++;
        work += nodes;
        if (nodes > res->largest_lattice) {
            res->largest_lattice = nodes;
            largest_seed = seed;
            for (int k = 0; k < 4; k++)
                largest_basis[k] = basis[k];
        }
        if (nodes < total) {
            if (allow_partial && nodes + covering_max_missing(total) >= total && nodes > cover_nodes &&
                nodes >= PARTIAL_MIN_NODES) {
                int placed = place_covering(&lat, target, seed, basis, &cover);
                if (placed > 0) {
                    cover_seed = seed;
                    cover_nodes = nodes;
                    for (int k = 0; k < 4; k++)
                        cover_basis[k] = basis[k];
                } else if (placed < 0) {
                    st = DC_GRID_AMBIGUOUS;
                }
            }
            continue;
        }
        dc_grid_placement pl[MAX_PLACEMENTS];
        uint32_t n = dc_grid_find_full_placements(&lat, target, pl, MAX_PLACEMENTS);
        if (n == 0) {
            if (!is_retry && !retried) {
                retried = 1;
                for (int k = 0; k < RETRY_SEEDS; k++)
                    retry[retries++] = lat.nodes[(uint64_t)nodes * (uint32_t)(k + 1) / (RETRY_SEEDS + 1)].blob;
            }
            continue;
        }
        int pick = choose_placement(&lat, target, pl, n);
        if (pick < 0 || !right_handed(&lat, target, &pl[pick])) {
            st = DC_GRID_AMBIGUOUS;
            continue;
        }
        res->matched = emit(&lat, target, &pl[pick], board_to_blob);
        dc_arena_release(arena, mark);
        return finish(res, DC_GRID_FOUND);
    }

    if (cover_seed >= 0) {
        dc_grid_lattice_grow(&lat, cover_seed, cover_basis);
        if (place_covering(&lat, target, cover_seed, cover_basis, &cover) > 0) {
            res->matched = emit(&lat, target, &cover, board_to_blob);
            dc_arena_release(arena, mark);
            /* the fills can complete the board: then it is whole */
            return finish(res, res->matched == total ? DC_GRID_FOUND : DC_GRID_PARTIAL);
        }
    }
    /* A part of the board that does not reach every row and column: only a
     * marker places it (the one placement with the big dot at the origin).
     * On other boards a part that fits in a single place up to rotation can
     * still be one the board's symmetry does not explain (an odd-row adots
     * board without its first row is an even-row one, turned onto itself
     * by a half turn): it is not placed. */
    if (allow_partial && largest_seed >= 0 && res->largest_lattice >= PARTIAL_MIN_NODES) {
        if (target->has_marker) {
            dc_grid_lattice_grow(&lat, largest_seed, largest_basis);
            dc_grid_placement pl[MAX_PARTIAL_PLACEMENTS];
            uint32_t n = dc_grid_find_partial_placements(&lat, target, pl, MAX_PARTIAL_PLACEMENTS);
            int pick = n > 0 && n <= MAX_PARTIAL_PLACEMENTS ? choose_placement(&lat, target, pl, n) : -1;
            if (pick >= 0 && right_handed(&lat, target, &pl[pick])) {
                res->matched = emit(&lat, target, &pl[pick], board_to_blob);
                dc_arena_release(arena, mark);
                return finish(res, DC_GRID_PARTIAL);
            }
        }
        st = DC_GRID_AMBIGUOUS;
    }
    dc_arena_release(arena, mark);
    return finish(res, st);
}
