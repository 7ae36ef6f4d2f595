#include "firmware/vision/grid_coded.h"

#include "common/coded.h"
#include "common/fixed.h"

#define UNREAD 2
/* q in Q8 (see grid_coded.h): small up to 1.3, big from 1.75; the two
 * classes sit at 1 and 2.25. */
#define SMALL_MAX_Q8 333
#define BIG_MIN_Q8 448
#define MISMATCH_SHARE 20 /* at most one read node in this many may disagree */
/* At most one node in this many may be dropped for rough rows or columns:
 * growth at a strongly distorted frame corner can misplace a few dots, each
 * costing the three of its triple; past that the lattice is not trusted. */
#define DROP_SHARE 8
/* A sheared reading shares rows with the true one, so a few of its windows
 * can agree by the code's own structure; it only rivals the best reading
 * with two or more agreeing windows and at least a quarter of its votes. */
#define RIVAL_SHARE 4

/* grid_place.h's matrix 4 g + r is S_g times rotation r: S_g =
 * dc_grid_matrix(4 g), rotation r = dc_grid_matrix(r). Each g is a reading
 * of the lattice; a lattice grown on any basis whose steps are board steps
 * with components within +-3 is read by one of them. */
#define SHEARS (DC_GRID_MATRIX_ALL / 4)
#define SHEAR(g) dc_grid_matrix(4 * (g))
#define ROTATION(r) dc_grid_matrix(r)

#define WINDOW DC_CODED_WINDOW
#define WINDOW_CELLS (DC_CODED_WINDOW * DC_CODED_WINDOW)
/* a window word holds one bit per cell */
typedef char window_word_fits[WINDOW_CELLS <= 16 ? 1 : -1];

static size_t align16(size_t n) { return (n + 15u) & ~(size_t)15u; }

size_t dc_grid_coded_bytes(uint32_t count)
{
    size_t n = count ? count : 1;
    /* bits, flags and votes here, and grid.c's keep (the code table is the caller's) */
    return 3 * align16(n) + align16(n * sizeof(dc_grid_placement)) + 80;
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

/* Area (Q32 px^2) of node i's lattice cell: the cross product of its steps
 * along the two lattice axes (central differences where it can); at the
 * lattice's edge, where an axis has no neighbour, of any two neighbour
 * steps among the eight, over the area (in cells) they span. 0: none. */
static int64_t cell_area(const dc_grid_lattice *lat, uint32_t i)
{
    static const int8_t offsets[8][2] = {{1, 0}, {0, 1}, {-1, 0}, {0, -1}, {1, 1}, {-1, -1}, {1, -1}, {-1, 1}};
    const dc_grid_node *n = &lat->nodes[i];
    int64_t su, sv, tu, tv, cell;
    if (axis_vector(lat, n->s, n->t, 1, 0, &su, &sv) && axis_vector(lat, n->s, n->t, 0, 1, &tu, &tv)) {
        cell = su * tv - sv * tu; /* coordinates below 2^29 keep it in int64 */
        return cell < 0 ? -cell : cell;
    }
    const dc_blob *here = node_blob(lat, (int32_t)i);
    for (int a = 0; a < 8; a++)
        for (int b = a + 1; b < 8; b++) {
            int32_t det = offsets[a][0] * offsets[b][1] - offsets[a][1] * offsets[b][0];
            int32_t na = dc_grid_cell(lat, n->s + offsets[a][0], n->t + offsets[a][1]);
            int32_t nb = dc_grid_cell(lat, n->s + offsets[b][0], n->t + offsets[b][1]);
            if (det == 0 || na < 0 || nb < 0)
                continue;
            int64_t au = (int64_t)node_blob(lat, na)->u - here->u, av = (int64_t)node_blob(lat, na)->v - here->v;
            int64_t bu = (int64_t)node_blob(lat, nb)->u - here->u, bv = (int64_t)node_blob(lat, nb)->v - here->v;
            cell = (au * bv - av * bu) / det;
            return cell < 0 ? -cell : cell;
        }
    return 0;
}

/* 0 small, 1 big, UNREAD (see grid_coded.h, step 1). rq2 is
 * (DIAMETER / PITCH)^2 in Q16. Any lattice basis of determinant 1 spans
 * the same cell area, so a sheared lattice reads alike. */
static uint8_t classify(const dc_grid_lattice *lat, uint32_t i, int64_t rq2)
{
    const dc_grid_node *n = &lat->nodes[i];
    int64_t cell = cell_area(lat, i);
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

typedef struct {
    const dc_grid_lattice *lat;
    const dc_target *tg;
    const dc_coded_table *code;
    uint8_t *bit;  /* per node: 0 small, 1 big, UNREAD */
    uint8_t *flag; /* per node: FLAG_DROPPED, FLAG_COVERED, FLAG_ROUGH */
    dc_grid_placement *votes;
} reader;

#define FLAG_DROPPED 1u
#define FLAG_COVERED 2u
#define FLAG_ROUGH 4u

/* Step 1 of grid_coded.h, for every node. */
static void classify_nodes(const reader *rd, dc_grid_coded_info *info)
{
    const dc_target *tg = rd->tg;
    int64_t rq2 = ((int64_t)tg->diameter_um * tg->diameter_um << 16) / ((int64_t)tg->pitch_um * tg->pitch_um);
    for (uint32_t i = 0; i < rd->lat->node_count; i++) {
        rd->bit[i] = classify(rd->lat, i, rq2);
        rd->flag[i] = 0;
        info->classified += rd->bit[i] != UNREAD;
    }
}

/* Reading g's coordinates (a, b) of lattice cell (s, t): SHEAR(g)^-1 (s, t),
 * the adjugate, as SHEAR(g) has determinant 1. A window is read from each
 * node as its top-left cell. */
static void window_origin(const int8_t *h, int32_t s, int32_t t, int32_t *a, int32_t *b)
{
    *a = h[3] * s - h[1] * t;
    *b = -h[2] * s + h[0] * t;
}

/* Lattice cell (s, t) of cell k (bit k of the word: column k % WINDOW, row
 * k / WINDOW) of the window whose top-left cell is (a0, b0) in reading h. */
static void window_cell(const int8_t *h, int32_t a0, int32_t b0, int32_t k, int32_t *s, int32_t *t)
{
    int32_t ua = a0 + k % WINDOW, ub = b0 + k / WINDOW;
    *s = h[0] * ua + h[1] * ub;
    *t = h[2] * ua + h[3] * ub;
}

/* Placement of the board on the lattice when the window with top-left
 * cell (a0, b0) in the reading's coordinates (lattice = SHEAR(g) x those)
 * reads board window (r0, c0) turned r times. */
static dc_grid_placement window_placement(int32_t g, int32_t a0, int32_t b0, int32_t r0, int32_t c0, int32_t r)
{
    /* board cell (a, b) of the window sits at window cell (i, j) =
     * (b, WINDOW - 1 - a) after one quarter turn (coded.h's dc_coded_rotate) */
    int32_t i = 0, j = 0;
    for (int32_t k = 0; k < r; k++) {
        int32_t ni = j, nj = WINDOW - 1 - i;
        i = ni;
        j = nj;
    }
    const int8_t *m = ROTATION(r), *h = SHEAR(g);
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

/* Step 2: reads every complete window of reading g; the matches' votes go
 * to rd->votes, and their count is returned. */
static uint32_t read_windows(const reader *rd, int32_t g, uint32_t *windows, uint32_t *matched)
{
    const dc_grid_lattice *lat = rd->lat;
    const int8_t *h = SHEAR(g);
    uint32_t n = 0;
    for (uint32_t q = 0; q < lat->node_count; q++) {
        int32_t a0, b0;
        window_origin(h, lat->nodes[q].s, lat->nodes[q].t, &a0, &b0);
        uint32_t w = 0;
        int complete = 1;
        for (int32_t k = 0; k < WINDOW_CELLS && complete; k++) {
            int32_t s, t;
            window_cell(h, a0, b0, k, &s, &t);
            int32_t node = dc_grid_cell(lat, s, t);
            if (node < 0 || rd->bit[node] == UNREAD)
                complete = 0;
            else
                w |= (uint32_t)rd->bit[node] << k;
        }
        if (!complete)
            continue;
        (*windows)++;
        int32_t r0, c0, rot;
        if (!dc_coded_table_find(rd->code, (uint16_t)w, &r0, &c0, &rot))
            continue;
        (*matched)++;
        rd->votes[n++] = window_placement(g, a0, b0, r0, c0, rot);
    }
    return n;
}

/* The vote most of the n votes agree with (the first such), and how many. */
static uint32_t most_voted(const dc_grid_placement *votes, uint32_t n, uint32_t *count)
{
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
    *count = top_n;
    return top;
}

/* Steps 2 and 3 over every reading. Under strong foreshortening a lattice
 * can grow on a basis other than the board's axes (a diagonal or a second
 * neighbour taken for an axis one); its windows are then read along
 * u = SHEAR(g)^-1 (s, t), for each g. The reading whose windows agree most
 * is the lattice's, its placement *p; any other vote of it contradicts, and
 * a rival reading (see RIVAL_SHARE) makes the lattice ambiguous. */
static dc_grid_coded_status choose_placement(const reader *rd, dc_grid_placement *p, int32_t *reading,
                                             dc_grid_coded_info *info)
{
    uint32_t nv = 0, best_n = 0, rival_n = 0;
    int32_t best_g = 0;
    for (int32_t g = 0; g < SHEARS; g++) {
        uint32_t windows = 0, matched = 0, top_n;
        uint32_t n = read_windows(rd, g, &windows, &matched);
        uint32_t top = most_voted(rd->votes, n, &top_n);
        if (top_n > best_n) {
            rival_n = best_n;
            best_n = top_n;
            best_g = g;
            nv = n;
            *p = rd->votes[top]; /* the next reading overwrites the votes */
            info->windows = windows;
            info->matched = matched;
        } else if (top_n > rival_n) {
            rival_n = top_n;
        }
    }
    info->agreeing = best_n;
    info->shear = (uint32_t)best_g;
    for (int k = 0; k < 4; k++)
        info->axes[k] = SHEAR(best_g)[k];
    *reading = best_g;
    if (best_n < nv || (rival_n >= 2 && rival_n * RIVAL_SHARE >= best_n))
        return DC_GRID_CODED_CONTRADICTED;
    return best_n == 0 ? DC_GRID_CODED_TOO_FEW : DC_GRID_CODED_OK;
}

static int32_t live_node(const reader *rd, const dc_grid_placement *p, int32_t r, int32_t c)
{
    if (r < 0 || c < 0 || r >= rd->tg->rows || c >= rd->tg->cols)
        return -1;
    int32_t node = dc_grid_placed_node(rd->lat, rd->tg, p, r, c);
    return node >= 0 && !(rd->flag[node] & FLAG_DROPPED) ? node : -1;
}

/* Step 4 of grid_coded.h: every node of a rough triple is dropped (which
 * of the three is wrong cannot be told: at a lattice's edge the culprit is
 * an end, and on a foreshortened board an error along the short axis only
 * shows in the rows of that axis). Returns 0 when that is more than
 * max_drops nodes. Dropping removes triples and cannot make new ones. */
static int smooth_by_dropping(const reader *rd, const dc_grid_placement *p, uint32_t max_drops, uint32_t *dropped)
{
    const dc_grid_lattice *lat = rd->lat;
    const dc_target *tg = rd->tg;
    uint32_t n = 0;
    for (int32_t r = 0; r < tg->rows; r++)
        for (int32_t c = 0; c < tg->cols; c++) {
            int32_t b = live_node(rd, p, r, c);
            if (b < 0)
                continue;
            for (int axis = 0; axis < 2; axis++) {
                int32_t dr = axis, dc = 1 - axis;
                int32_t a = live_node(rd, p, r - dr, c - dc), z = live_node(rd, p, r + dr, c + dc);
                if (a < 0 || z < 0 || dc_grid_triple_smooth(lat, a, b, z))
                    continue;
                /* marked, not dropped yet, so that every rough triple is seen */
                rd->flag[a] |= FLAG_ROUGH;
                rd->flag[b] |= FLAG_ROUGH;
                rd->flag[z] |= FLAG_ROUGH;
            }
        }
    for (uint32_t i = 0; i < lat->node_count; i++)
        if (rd->flag[i] & FLAG_ROUGH) {
            rd->flag[i] |= FLAG_DROPPED;
            n++;
        }
    *dropped = n;
    return n <= max_drops;
}

/* Steps 3 and 4: a node the placement puts off the board is misplaced and
 * dropped, and counts with the rough ones against the limit. */
static dc_grid_coded_status drop_misplaced(const reader *rd, const dc_grid_placement *p, dc_grid_coded_info *info)
{
    const dc_grid_lattice *lat = rd->lat;
    uint32_t off_board = 0;
    for (uint32_t i = 0; i < lat->node_count; i++) {
        int32_t row, col;
        if (!dc_grid_placed_board(rd->tg, p, lat->nodes[i].s, lat->nodes[i].t, &row, &col)) {
            rd->flag[i] |= FLAG_DROPPED;
            off_board++;
        }
    }
    uint32_t max_drops = lat->node_count / DROP_SHARE;
    if (off_board > max_drops || !smooth_by_dropping(rd, p, max_drops - off_board, &info->dropped))
        return DC_GRID_CODED_CONTRADICTED;
    return DC_GRID_CODED_OK;
}

/* Step 4's last check: few enough read nodes disagree with the code. */
static dc_grid_coded_status check_code(const reader *rd, const dc_grid_placement *p, dc_grid_coded_info *info)
{
    const dc_target *tg = rd->tg;
    uint32_t read = 0;
    for (int32_t r = 0; r < tg->rows; r++)
        for (int32_t c = 0; c < tg->cols; c++) {
            int32_t node = live_node(rd, p, r, c);
            if (node < 0 || rd->bit[node] == UNREAD)
                continue;
            read++;
            info->mismatched += rd->bit[node] != dc_coded_bit(tg->cols, tg->rows, r, c);
        }
    if (info->mismatched > 1 && info->mismatched * MISMATCH_SHARE > read)
        return DC_GRID_CODED_CONTRADICTED;
    return DC_GRID_CODED_OK;
}

/* Step 5 of grid_coded.h: flags covered the nodes of every window of
 * reading g whose cells are all present, none dropped, and at most one
 * of them unread or of the other size than the code has under p (a misread
 * dot leaves its windows one off, and the placement is known now). */
static void cover_windows(const reader *rd, int32_t g, const dc_grid_placement *p)
{
    const dc_grid_lattice *lat = rd->lat;
    const int8_t *h = SHEAR(g);
    for (uint32_t q = 0; q < lat->node_count; q++) {
        int32_t a0, b0;
        window_origin(h, lat->nodes[q].s, lat->nodes[q].t, &a0, &b0);
        int32_t cells[WINDOW_CELLS], errors = 0, k;
        for (k = 0; k < WINDOW_CELLS && errors <= 1; k++) {
            int32_t ls, lt, row, col;
            window_cell(h, a0, b0, k, &ls, &lt);
            int32_t node = dc_grid_cell(lat, ls, lt);
            if (node < 0 || (rd->flag[node] & FLAG_DROPPED) || !dc_grid_placed_board(rd->tg, p, ls, lt, &row, &col))
                break;
            errors += rd->bit[node] != dc_coded_bit(rd->tg->cols, rd->tg->rows, row, col);
            cells[k] = node;
        }
        if (k == WINDOW_CELLS && errors <= 1)
            for (k = 0; k < WINDOW_CELLS; k++)
                rd->flag[cells[k]] |= FLAG_COVERED;
    }
}

/* Step 5: a node no agreeing window covers is kept when it continues both
 * its row and its column smoothly from two covered nodes (and then counts
 * as covered). One line would not do: at the edge of a lattice a dot one
 * step along the board's short axis can continue a long-axis line within
 * its tolerance. */
static int extends_covered(const reader *rd, const dc_grid_placement *p, int32_t r, int32_t c, int32_t node)
{
    static const int8_t dirs[4][2] = {{0, 1}, {0, -1}, {1, 0}, {-1, 0}};
    int along[2] = {0, 0};
    for (int d = 0; d < 4; d++) {
        int32_t a = live_node(rd, p, r + dirs[d][0], c + dirs[d][1]);
        int32_t b = live_node(rd, p, r + 2 * dirs[d][0], c + 2 * dirs[d][1]);
        if (a >= 0 && b >= 0 && (rd->flag[a] & FLAG_COVERED) && (rd->flag[b] & FLAG_COVERED) &&
            dc_grid_triple_smooth(rd->lat, node, a, b))
            along[d / 2] = 1;
    }
    return along[0] && along[1];
}

/* Step 5: grows the covered part along smooth rows and columns, over the
 * dots whose windows did not read (a misread dot and its neighbours). */
static void grow_covered(const reader *rd, const dc_grid_placement *p)
{
    for (int changed = 1; changed;) {
        changed = 0;
        for (int32_t r = 0; r < rd->tg->rows; r++)
            for (int32_t c = 0; c < rd->tg->cols; c++) {
                int32_t node = live_node(rd, p, r, c);
                if (node >= 0 && !(rd->flag[node] & FLAG_COVERED) && extends_covered(rd, p, r, c, node)) {
                    rd->flag[node] |= FLAG_COVERED;
                    changed = 1;
                }
            }
    }
}

/* A dot seen so edge-on that it is both long (minor / major below 2/5,
 * about 66 degrees from the line of sight) and sharp at the ends of its
 * major axis (their radius of curvature, b^2 / a = minor^2 / (2 major),
 * below 1.5 px, within the image's and canny's blur) has its centre slide
 * along the major axis by up to 0.5 px: those ends' edges pull in by most of
 * a pixel, and unequally. Measured on the steep coded rig (obliquities to 80
 * degrees, tests/py/test_coded_steep.py): every other dot's centre was
 * within 0.07 px of the truth, these up to 0.55 px. Its size still reads
 * (its area, step 1, is barely touched), so it still helps locate the board;
 * only its centre is not reported. */
static int thin(const dc_blob *b)
{
    int64_t minor = b->minor, major = b->major;
    return 5 * minor < 2 * major && minor * minor < 3 * major * DC_Q16_ONE;
}

/* Step 5's limits on the covered nodes that are not thin, which keep
 * receives. The whole board in view needs only its orientation from the
 * code, and a board with one window has only one to agree; a part of it
 * needs the limits of grid_coded.h, on the dots it reports. */
static dc_grid_coded_status report(const reader *rd, const dc_grid_placement *p, uint8_t *keep,
                                   dc_grid_coded_info *info)
{
    const dc_target *tg = rd->tg;
    uint32_t placed = 0;
    int32_t rmin = INT32_MAX, rmax = INT32_MIN, cmin = INT32_MAX, cmax = INT32_MIN;
    for (int32_t r = 0; r < tg->rows; r++)
        for (int32_t c = 0; c < tg->cols; c++) {
            int32_t node = live_node(rd, p, r, c);
            if (node < 0 || !(rd->flag[node] & FLAG_COVERED))
                continue;
            if (thin(node_blob(rd->lat, node))) {
                info->thin++;
                continue;
            }
            placed++;
            info->misread += rd->bit[node] != UNREAD && rd->bit[node] != dc_coded_bit(tg->cols, tg->rows, r, c);
            if (keep != NULL)
                keep[node] = 1;
            rmin = r < rmin ? r : rmin;
            rmax = r > rmax ? r : rmax;
            cmin = c < cmin ? c : cmin;
            cmax = c > cmax ? c : cmax;
        }
    info->reported = placed;
    info->dropped = rd->lat->node_count - placed;
    uint32_t board_windows = (uint32_t)(tg->cols - (WINDOW - 1)) * (uint32_t)(tg->rows - (WINDOW - 1));
    uint32_t agreeing = info->agreeing;
    int whole = placed == dc_target_dot_count(tg) && agreeing >= (board_windows < 2 ? board_windows : 2);
    if (whole || (agreeing >= 2 && placed >= DC_GRID_CODED_MIN_DOTS && rmax - rmin >= DC_GRID_CODED_MIN_SPAN &&
                  cmax - cmin >= DC_GRID_CODED_MIN_SPAN))
        return DC_GRID_CODED_OK;
    if (keep != NULL)
        for (uint32_t i = 0; i < rd->lat->node_count; i++)
            keep[i] = 0;
    return DC_GRID_CODED_TOO_FEW;
}

static void clear_info(dc_grid_coded_info *info)
{
    info->classified = info->windows = info->matched = info->agreeing = info->mismatched = 0;
    info->dropped = info->reported = info->shear = info->thin = info->misread = 0;
    for (int k = 0; k < 4; k++)
        info->axes[k] = SHEAR(0)[k];
}

dc_grid_coded_status dc_grid_coded_place(const dc_grid_lattice *lat, const dc_target *tg, const dc_coded_table *code,
                                         dc_arena *arena, dc_grid_placement *out, uint8_t *keep,
                                         dc_grid_coded_info *info)
{
    dc_grid_coded_info local;
    if (info == NULL)
        info = &local;
    clear_info(info);
    if (keep != NULL)
        for (uint32_t i = 0; i < lat->node_count; i++)
            keep[i] = 0;
    if (lat->node_count < DC_GRID_CODED_MIN_DOTS && lat->node_count < dc_target_dot_count(tg))
        return DC_GRID_CODED_TOO_FEW;
    size_t mark = dc_arena_mark(arena);
    reader rd = {lat, tg, code, NULL, NULL, NULL};
    rd.bit = dc_arena_alloc(arena, lat->node_count);
    rd.flag = dc_arena_alloc(arena, lat->node_count);
    rd.votes = dc_arena_alloc_array(arena, lat->node_count, sizeof(dc_grid_placement));
    dc_grid_coded_status st = DC_GRID_CODED_E_ARENA;
    dc_grid_placement p = {0, 0, 0};
    int32_t reading = 0;
    if (rd.bit != NULL && rd.flag != NULL && rd.votes != NULL) {
        classify_nodes(&rd, info);
        st = choose_placement(&rd, &p, &reading, info);
    }
    if (st == DC_GRID_CODED_OK)
        st = drop_misplaced(&rd, &p, info);
    if (st == DC_GRID_CODED_OK)
        st = check_code(&rd, &p, info);
    if (st == DC_GRID_CODED_OK) {
        cover_windows(&rd, reading, &p);
        grow_covered(&rd, &p);
        st = report(&rd, &p, keep, info);
    }
    if (st == DC_GRID_CODED_OK)
        *out = p;
    dc_arena_release(arena, mark);
    return st;
}
