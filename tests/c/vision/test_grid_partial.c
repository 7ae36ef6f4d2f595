/* Grid ordering of plain boards seen with a few dots missing (grid.h): with
 * allow_partial such a board is PARTIAL with its true indices when its
 * lattice reaches every row and column and the board's orientation rule
 * holds; a whole outer row lost, a marker lost, a part that only fits by
 * a rotation the board does not have, are refused. Candidates come from a
 * tilted, rolled board through a pinhole with barrel distortion; each
 * knows the board dot it came from. (Tests may use floating point.) */
#include "tests/c/test_util.h"

#include "firmware/vision/grid.h"
#include "tests/c/vision/grid_test_util.h"

#define MAX_CAND 512
#define MAX_LOST 12

typedef struct {
    dc_blob blobs[MAX_CAND];
    int32_t truth[MAX_CAND]; /* row * cols + col */
    uint32_t count;
} scene;

/* Roll and tilt as (cos, sin) pairs, so no libm is needed. */
typedef struct {
    double roll_c, roll_s, tilt_c, tilt_s;
} pose;

/* The dots not drawn: (row, col) pairs; rows or cols -1 count from the end. */
typedef struct {
    int n;
    int rc[MAX_LOST][2];
} lost;

static uint8_t arena_buf[1 << 20];
static uint32_t rng = 777;

static double urand(void) { return dc_test_urand(&rng); }

static int is_lost(const dc_target *t, const lost *l, int r, int c)
{
    for (int k = 0; k < l->n; k++) {
        int lr = l->rc[k][0] < 0 ? t->rows + l->rc[k][0] : l->rc[k][0];
        int lc = l->rc[k][1] < 0 ? t->cols + l->rc[k][1] : l->rc[k][1];
        if (lr == r && lc == c)
            return 1;
    }
    return 0;
}

/* The board (pitch 25 mm, dots 0.4 pitch, a marker twice that) 700 mm from
 * a 900 px camera, rolled then tilted about the image's horizontal axis,
 * k1 = -0.2; the candidates in random order. */
static void make_scene(scene *sc, const dc_target *t, const pose *p, const lost *l)
{
    const double pitch = 25, f = 900, cx = 640, cy = 480, k1 = -0.2, dist = 700;
    double w = t->kind == DC_GRID_ASYMMETRIC ? 2 * t->cols - 1 : t->cols, h = t->rows;
    sc->count = 0;
    for (int r = 0; r < t->rows; r++)
        for (int c = 0; c < t->cols; c++) {
            if (is_lost(t, l, r, c))
                continue;
            double x = ((t->kind == DC_GRID_ASYMMETRIC ? 2 * c + (r % 2) : c) - (w - 1) / 2) * pitch;
            double y = (r - (h - 1) / 2) * pitch;
            double xr = x * p->roll_c - y * p->roll_s, yr = x * p->roll_s + y * p->roll_c;
            double X = xr, Y = yr * p->tilt_c, Z = dist + yr * p->tilt_s;
            double xn = X / Z, yn = Y / Z, d = 1 + k1 * (xn * xn + yn * yn);
            double diameter = 0.4 * pitch * f / Z * (t->has_marker && r == 0 && c == 0 ? 2.0 : 1.0);
            dc_blob *b = &sc->blobs[sc->count];
            memset(b, 0, sizeof *b);
            b->u = dc_test_q16(cx + f * xn * d + (urand() - 0.5) * 0.1);
            b->v = dc_test_q16(cy + f * yn * d + (urand() - 0.5) * 0.1);
            b->major = dc_test_q16(diameter * 1.05);
            b->minor = dc_test_q16(diameter * 0.95);
            b->contrast = 120;
            b->edge_points = 60;
            b->polarity = DC_POLARITY_DARK;
            sc->truth[sc->count++] = r * t->cols + c;
        }
    dc_test_shuffle(sc->blobs, sc->truth, sc->count, &rng);
}

static dc_grid_status order(const scene *sc, const dc_target *t, int partial, int32_t *map, dc_grid_result *res)
{
    return dc_test_grid_order(sc->blobs, sc->count, t, partial, arena_buf, sizeof arena_buf, map, res);
}

static int rotation_of(const scene *sc, const dc_target *t, const int32_t *map)
{
    return dc_test_truth_rotation(sc->truth, t, map, 0);
}

static const char *const KINDS[] = {
    "dots:9x6:25",        /* symmetric, rectangular: the convention */
    "dots:7x7:25",        /* symmetric, square: the convention among four */
    "adots:4x11:20",      /* odd rows: the staggering */
    "adots:5x8:20",       /* even rows: the convention */
    "dots:10x10:25:marker", /* the marker */
};

/* cos, sin of rolls 8, 100, 172 and 260 degrees; tilts 0, 35 and 55 degrees. */
static const pose POSES[] = {
    {0.990268, 0.139173, 1.0, 0.0},
    {-0.173648, 0.984808, 0.819152, 0.573576},
    {-0.990268, 0.139173, 0.573576, 0.819152},
    {-0.173648, -0.984808, 0.819152, -0.573576},
};

/* 1 to 3 dots at corners (the marker's corner is tried apart), on edges,
 * inside, and a corner cut off from the lattice by its two lost
 * neighbours (filled back from its diagonal). */
static const lost PLACED[] = {
    {1, {{-1, -1}}},
    {1, {{0, 3}}},
    {1, {{3, 2}}},
    {2, {{-1, 0}, {-1, 1}}},
    {3, {{0, -1}, {0, -2}, {1, -1}}},
    {2, {{-1, 1}, {-2, 0}}}, /* (-1, 0) stays: isolated, filled */
    {3, {{1, 1}, {-1, -2}, {4, 0}}},
    {1, {{0, 0}}},           /* not for the marker board */
    {2, {{0, 1}, {1, 0}}},   /* for the marker: its two neighbours */
};

static void test_plain_boards_with_dots_lost_are_placed_true(void **state)
{
    (void)state;
    static scene sc;
    int32_t map[DC_TARGET_MAX_DOTS];
    for (size_t kind = 0; kind < sizeof KINDS / sizeof KINDS[0]; kind++) {
        dc_target t = dc_test_target(KINDS[kind]);
        uint32_t total = dc_target_dot_count(&t);
        int fixed = t.has_marker || (t.kind == DC_GRID_ASYMMETRIC && t.rows % 2 == 1);
        for (size_t p = 0; p < sizeof POSES / sizeof POSES[0]; p++) {
            lost none = {0, {{0, 0}}};
            make_scene(&sc, &t, &POSES[p], &none);
            assert_int_equal(order(&sc, &t, 1, map, NULL), DC_GRID_FOUND);
            int whole = rotation_of(&sc, &t, map);
            if (whole < 0 || (fixed && whole != 0))
                fail_msg("%s pose %zu: the whole board's rotation %d", KINDS[kind], p, whole);
            for (size_t c = 0; c < sizeof PLACED / sizeof PLACED[0]; c++) {
                const lost *l = &PLACED[c];
                if (t.has_marker && l->rc[0][0] == 0 && l->rc[0][1] == 0)
                    continue;
                make_scene(&sc, &t, &POSES[p], l);
                dc_grid_result res;
                dc_grid_status st = order(&sc, &t, 1, map, &res);
                int rot = rotation_of(&sc, &t, map);
                if (st != DC_GRID_PARTIAL || res.matched != total - (uint32_t)l->n || rot != whole)
                    fail_msg("%s pose %zu case %zu: status %d, %u of %u dots, rotation %d (whole board %d)",
                             KINDS[kind], p, c, st, res.matched, total - (uint32_t)l->n, rot, whole);
                /* a part is reported only when asked for */
                assert_int_equal(order(&sc, &t, 0, map, NULL), DC_GRID_NO_GRID);
            }
        }
    }
}

static lost outer_row(const dc_target *t, int row)
{
    lost l = {0, {{0, 0}}};
    for (int c = 0; c < t->cols && l.n < MAX_LOST; c++) {
        l.rc[l.n][0] = row;
        l.rc[l.n++][1] = c;
    }
    return l;
}

static lost outer_col(const dc_target *t, int col)
{
    lost l = {0, {{0, 0}}};
    for (int r = 0; r < t->rows && l.n < MAX_LOST; r++) {
        l.rc[l.n][0] = r;
        l.rc[l.n++][1] = col;
    }
    return l;
}

static void refused(const char *spec, const pose *p, const lost *l, const char *what)
{
    static scene sc;
    int32_t map[DC_TARGET_MAX_DOTS];
    dc_target t = dc_test_target(spec);
    make_scene(&sc, &t, p, l);
    dc_grid_status st = order(&sc, &t, 1, map, NULL);
    if (st != DC_GRID_AMBIGUOUS && st != DC_GRID_NO_GRID)
        fail_msg("%s, %s: status %d", spec, what, st);
    for (uint32_t k = 0; k < dc_target_dot_count(&t); k++)
        assert_int_equal(map[k], -1);
}

static void test_ambiguous_placements_are_refused(void **state)
{
    (void)state;
    for (size_t p = 0; p < sizeof POSES / sizeof POSES[0]; p++) {
        for (size_t kind = 0; kind < 4; kind++) {
            dc_target t = dc_test_target(KINDS[kind]);
            lost l = outer_row(&t, 0);
            refused(KINDS[kind], &POSES[p], &l, "first row lost");
            l = outer_col(&t, t.cols - 1);
            refused(KINDS[kind], &POSES[p], &l, "last column lost");
        }
        /* an odd-row adots board without its first or last row is an
         * even-row one: a half turn fits it too, and the staggering no
         * longer tells which */
        dc_target odd = dc_test_target("adots:4x11:20");
        lost l = outer_row(&odd, odd.rows - 1);
        refused("adots:4x11:20", &POSES[p], &l, "last row lost");
        /* without the last dot of each odd row every col index is still
         * reached, but the board's X extent is not */
        lost odd_ends = {4, {{1, 4}, {3, 4}, {5, 4}, {7, 4}}};
        refused("adots:5x8:20", &POSES[p], &odd_ends, "odd rows' last dots lost");
        /* the marker lost, alone or with a neighbour */
        lost marker = {1, {{0, 0}}};
        refused("dots:10x10:25:marker", &POSES[p], &marker, "marker lost");
        lost marker_and = {2, {{0, 0}, {1, 0}}};
        refused("dots:10x10:25:marker", &POSES[p], &marker_and, "marker and a neighbour lost");
        /* more dots lost than a few: 4 of the 20 */
        lost many = {4, {{1, 1}, {1, 2}, {2, 1}, {2, 2}}};
        refused("dots:5x4:25", &POSES[p], &many, "4 of 20 dots lost");
    }
}

/* A marker board needs no whole rows: the marker places a part of it. */
static void test_marker_places_a_board_without_its_last_column(void **state)
{
    (void)state;
    static scene sc;
    int32_t map[100];
    dc_target t = dc_test_target("dots:10x10:25:marker");
    for (size_t p = 0; p < sizeof POSES / sizeof POSES[0]; p++) {
        lost l = outer_col(&t, 9);
        make_scene(&sc, &t, &POSES[p], &l);
        dc_grid_result res;
        assert_int_equal(order(&sc, &t, 1, map, &res), DC_GRID_PARTIAL);
        assert_int_equal(res.matched, 90);
        assert_int_equal(rotation_of(&sc, &t, map), 0);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plain_boards_with_dots_lost_are_placed_true),
        cmocka_unit_test(test_ambiguous_placements_are_refused),
        cmocka_unit_test(test_marker_places_a_board_without_its_last_column),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
