/* Grid ordering on synthetic candidate lists: boards projected through a
 * pinhole camera with tilt, in-plane rotation and barrel distortion, with
 * missing dots and clutter. The projection is the ground truth: each
 * candidate knows which board dot it came from. (Tests may use floating
 * point; the library may not.) */
#include "tests/c/test_util.h"

#include "firmware/vision/grid.h"
#include "tests/c/vision/grid_test_util.h"

#define MAX_CAND 4096

typedef struct {
    double f, cx, cy, k1;        /* camera */
    double tilt_deg, tilt_axis_deg, spin_deg, distance_mm; /* pose */
    int mirrored;                /* board seen from behind (a mirror image) */
} view;

typedef struct {
    dc_blob blobs[MAX_CAND];
    int32_t truth[MAX_CAND]; /* board index k = row * cols + col, or -1 for clutter */
    uint32_t count;
} scene;

static uint8_t arena_buf[4 << 20];
static uint32_t rng_state = 12345;

static double urand(void) { return dc_test_urand(&rng_state); }

/* The vision tests link without libm, so the few functions needed are here. */
#define PI 3.14159265358979323846

static double wrap_pi(double a)
{
    while (a > PI)
        a -= 2 * PI;
    while (a < -PI)
        a += 2 * PI;
    return a;
}

static double t_sin(double a)
{
    a = wrap_pi(a);
    double term = a, sum = a;
    for (int n = 1; n < 12; n++) {
        term *= -a * a / ((2 * n) * (2 * n + 1));
        sum += term;
    }
    return sum;
}

static double t_cos(double a) { return t_sin(a + PI / 2); }

static double syn_sqrt_abs(double v)
{
    double x = v < 0 ? -v : v, r = x > 1 ? x : 1;
    for (int i = 0; i < 60; i++)
        r = 0.5 * (r + x / r);
    return r;
}

/* Projects board point (x, y) mm; returns the pixel and the scale px/mm. */
static void project(const view *vw, double x, double y, double *u, double *v, double *scale)
{
    double sp = vw->spin_deg * PI / 180, ta = vw->tilt_axis_deg * PI / 180, tl = vw->tilt_deg * PI / 180;
    if (vw->mirrored)
        x = -x;
    double xs = x * t_cos(sp) - y * t_sin(sp), ys = x * t_sin(sp) + y * t_cos(sp);
    /* tilt about an in-plane axis at angle ta through the board centre */
    double a = xs * t_cos(ta) + ys * t_sin(ta), b = -xs * t_sin(ta) + ys * t_cos(ta);
    double bz = b * t_sin(tl);
    b = b * t_cos(tl);
    double X = a * t_cos(ta) - b * t_sin(ta), Y = a * t_sin(ta) + b * t_cos(ta), Z = vw->distance_mm + bz;
    double xn = X / Z, yn = Y / Z, r2 = xn * xn + yn * yn, d = 1 + vw->k1 * r2;
    *u = vw->cx + vw->f * xn * d;
    *v = vw->cy + vw->f * yn * d;
    *scale = vw->f / Z * d;
}

static void add_blob(scene *sc, double u, double v, double diameter, uint16_t contrast, int32_t truth)
{
    if (sc->count >= MAX_CAND)
        return;
    dc_blob *b = &sc->blobs[sc->count];
    memset(b, 0, sizeof *b);
    b->u = dc_test_q16(u);
    b->v = dc_test_q16(v);
    b->major = dc_test_q16(diameter * 1.05);
    b->minor = dc_test_q16(diameter * 0.95);
    b->contrast = contrast;
    b->edge_points = 60;
    b->polarity = DC_POLARITY_DARK;
    sc->truth[sc->count++] = truth;
}

/* A coded board's dot read as the other size, and a column whose dots are
 * missing with the columns after it moved one pitch back to close the gap
 * (-1: none). */
static int misread_row = -1, misread_col = -1, seam_col = -1;

/* Adds the board's dots (centred on the optical axis + offset), skipping
 * those for which skip(row, col) is true. */
static void add_board(scene *sc, const dc_target *t, const view *vw, double pitch, double off_u, double off_v,
                      int (*omit)(int, int), int32_t truth_base)
{
    double w = 0, h = (t->rows - 1) * pitch;
    for (int r = 0; r < t->rows; r++)
        for (int c = 0; c < t->cols; c++) {
            double x = (t->kind == DC_GRID_ASYMMETRIC ? 2 * c + (r % 2) : c) * pitch;
            if (x > w)
                w = x;
        }
    for (int r = 0; r < t->rows; r++)
        for (int c = 0; c < t->cols; c++) {
            if (omit && omit(r, c))
                continue;
            double x = (t->kind == DC_GRID_ASYMMETRIC ? 2 * c + (r % 2) : c) * pitch - w / 2;
            double y = r * pitch - h / 2, u, v, s;
            project(vw, x, y, &u, &v, &s);
            double diameter = 0.4 * pitch * s * (t->has_marker && r == 0 && c == 0 ? 2.0 : 1.0);
            if (t->coded) {
                /* the code is read from dot area against the lattice cell's,
                 * so here the dots foreshorten as the lattice does */
                double ua, va, ub, vb, uc, vc, ud, vd, sd;
                project(vw, x + 0.5, y, &ua, &va, &sd);
                project(vw, x - 0.5, y, &ub, &vb, &sd);
                project(vw, x, y + 0.5, &uc, &vc, &sd);
                project(vw, x, y - 0.5, &ud, &vd, &sd);
                double det = (ua - ub) * (vc - vd) - (va - vb) * (uc - ud);
                diameter = 0.4 * pitch * syn_sqrt_abs(det);
                if (dc_target_dot_is_big(t, r, c) != (misread_row == r && misread_col == c))
                    diameter *= 1.5;
            }
            if (seam_col >= 0 && c > seam_col) /* close the gap of the missing column: an off-by-one */
                project(vw, x - pitch, y, &u, &v, &s);
            add_blob(sc, u + off_u + (urand() - 0.5) * 0.1, v + off_v + (urand() - 0.5) * 0.1, diameter, 120,
                     truth_base < 0 ? -1 : truth_base + r * t->cols + c);
        }
}

static void shuffle(scene *sc)
{
    dc_test_shuffle(sc->blobs, sc->truth, sc->count, &rng_state);
}

/* A scene of board t alone, seen as vw, its dots in random order. */
static scene *shuffled_board(const dc_target *t, const view *vw, double pitch)
{
    scene *sc = calloc(1, sizeof *sc);
    assert_non_null(sc);
    add_board(sc, t, vw, pitch, 0, 0, NULL, 0);
    shuffle(sc);
    return sc;
}

static dc_grid_status run(const scene *sc, const dc_target *t, int partial, int32_t *map, dc_grid_result *res)
{
    return dc_test_grid_order(sc->blobs, sc->count, t, partial, arena_buf, sizeof arena_buf, map, res);
}

/* The map is the truth, or the truth under one rotation symmetry of the
 * board (never a mirror), for every board dot; that rotation, or -1. */
static int match_truth(const scene *sc, const dc_target *t, const int32_t *map)
{
    return dc_test_truth_rotation(sc->truth, t, map, 1);
}

/* cross(+X, +Y) of the emitted ordering in the image, using the whole board. */
static double handedness(const scene *sc, const dc_target *t, const int32_t *map)
{
    const dc_blob *o = &sc->blobs[map[0]], *x = &sc->blobs[map[t->cols - 1]],
                  *y = &sc->blobs[map[(t->rows - 1) * t->cols]];
    double xu = x->u - o->u, xv = x->v - o->v, yu = y->u - o->u, yv = y->v - o->v;
    return xu * yv - xv * yu;
}

static const view upright = {1000, 640, 480, 0.0, 10, 0, 0, 600, 0};

static void test_upright_symmetric_follows_convention(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:10x8:25");
    scene *sc = shuffled_board(&t, &upright, 25);
    int32_t map[80];
    dc_grid_result res;
    assert_int_equal(run(sc, &t, 0, map, &res), DC_GRID_FOUND);
    assert_int_equal(res.matched, 80);
    /* upright board: exactly the truth (row 0 at the top, col 0 at the left) */
    assert_int_equal(match_truth(sc, &t, map), 0);
    free(sc);
}

static void test_upside_down_symmetric_is_reordered_upright(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:10x8:25");
    scene *sc = calloc(1, sizeof *sc);
    view vw = upright;
    vw.spin_deg = 175;
    add_board(sc, &t, &vw, 25, 0, 0, NULL, 0);
    shuffle(sc);
    int32_t map[80];
    assert_int_equal(run(sc, &t, 0, map, NULL), DC_GRID_FOUND);
    assert_int_equal(match_truth(sc, &t, map), 2);
    assert_true(sc->blobs[map[0]].u < sc->blobs[map[9]].u);  /* col 0 on the left */
    assert_true(sc->blobs[map[0]].v < sc->blobs[map[70]].v); /* row 0 on top */
    free(sc);
}

static void test_portrait_and_rolled_boards_keep_one_convention(void **state)
{
    (void)state;
    /* Rectangular board near the portrait pose: always +X down the image
     * (no flip between 85 and 95 degrees of roll). Square board near any
     * quarter turn: +X along +u. */
    dc_target rect = dc_test_target("dots:10x8:25");
    dc_target square = dc_test_target("dots:7x7:25");
    for (int spin = 80; spin <= 100; spin += 5) {
        scene *sc = calloc(1, sizeof *sc);
        view vw = upright;
        vw.spin_deg = spin;
        add_board(sc, &rect, &vw, 25, 0, 0, NULL, 0);
        int32_t map[80];
        assert_int_equal(run(sc, &rect, 0, map, NULL), DC_GRID_FOUND);
        assert_true(match_truth(sc, &rect, map) >= 0);
        assert_true(sc->blobs[map[9]].v > sc->blobs[map[0]].v + 100 * DC_Q16_ONE); /* row 0 runs down */
        free(sc);
        for (int quarter = 0; quarter < 4; quarter++) {
            sc = calloc(1, sizeof *sc);
            vw.spin_deg = spin - 90 + 90 * quarter;
            add_board(sc, &square, &vw, 25, 0, 0, NULL, 0);
            int32_t map_sq[49];
            assert_int_equal(run(sc, &square, 0, map_sq, NULL), DC_GRID_FOUND);
            assert_true(match_truth(sc, &square, map_sq) >= 0);
            dc_q16 du = sc->blobs[map_sq[6]].u - sc->blobs[map_sq[0]].u;
            dc_q16 dv = sc->blobs[map_sq[6]].v - sc->blobs[map_sq[0]].v;
            assert_true(du > 0 && du > (dv < 0 ? -dv : dv)); /* +X within 45 degrees of +u */
            free(sc);
        }
    }
}

static void test_strong_tilt_and_barrel_distortion(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:10x8:25:d15");
    const double spins[] = {0, 30, 60, 100, 150, 200, 290};
    const double axes[] = {0, 45, 90, 135};
    for (size_t i = 0; i < sizeof spins / sizeof spins[0]; i++)
        for (size_t j = 0; j < sizeof axes / sizeof axes[0]; j++) {
            view vw = {900, 640, 480, -0.3, 50, axes[j], spins[i], 420, 0};
            scene *sc = shuffled_board(&t, &vw, 25);
            int32_t map[80];
            dc_grid_status st = run(sc, &t, 0, map, NULL);
            if (st != DC_GRID_FOUND)
                fail_msg("spin %g axis %g: status %d", spins[i], axes[j], st);
            assert_true(match_truth(sc, &t, map) >= 0);
            assert_true(handedness(sc, &t, map) > 0);
            free(sc);
        }
}

static void test_marker_fixes_orientation(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:10x10:25.4:marker");
    for (int spin = 0; spin < 360; spin += 45) {
        view vw = {800, 320, 240, -0.1, 35, 20, spin, 900, 0};
        scene *sc = shuffled_board(&t, &vw, 25.4);
        int32_t map[100];
        assert_int_equal(run(sc, &t, 0, map, NULL), DC_GRID_FOUND);
        assert_int_equal(match_truth(sc, &t, map), 0); /* exactly the truth, marker at (0, 0) */
        free(sc);
    }
}

static void test_asymmetric_staggering_fixes_orientation(void **state)
{
    (void)state;
    dc_target t = dc_test_target("adots:4x11:20");
    for (int spin = 0; spin < 360; spin += 40) {
        view vw = {1000, 640, 480, -0.2, 40, 60, spin, 500, 0};
        scene *sc = shuffled_board(&t, &vw, 20);
        int32_t map[44];
        assert_int_equal(run(sc, &t, 0, map, NULL), DC_GRID_FOUND);
        assert_int_equal(match_truth(sc, &t, map), 0);
        free(sc);
    }
}

static void test_mirrored_asymmetric_board_is_not_ordered(void **state)
{
    (void)state;
    /* Seen from behind, an even-row adots board has no right-handed
     * ordering (its only symmetry is the half turn). */
    dc_target t = dc_test_target("adots:4x10:20");
    scene *sc = calloc(1, sizeof *sc);
    view vw = {1000, 640, 480, 0, 20, 0, 30, 500, 1};
    add_board(sc, &t, &vw, 20, 0, 0, NULL, 0);
    int32_t map[40];
    assert_int_not_equal(run(sc, &t, 0, map, NULL), DC_GRID_FOUND);
    /* the same board seen from the front is found */
    memset(sc, 0, sizeof *sc);
    vw.mirrored = 0;
    add_board(sc, &t, &vw, 20, 0, 0, NULL, 0);
    assert_int_equal(run(sc, &t, 0, map, NULL), DC_GRID_FOUND);
    assert_true(match_truth(sc, &t, map) >= 0);
    /* an odd-row board is mirror-symmetric: its mirror image is ordered, right-handed */
    dc_target odd = dc_test_target("adots:4x11:20");
    memset(sc, 0, sizeof *sc);
    vw.mirrored = 1;
    add_board(sc, &odd, &vw, 20, 0, 0, NULL, 0);
    int32_t map_odd[44];
    assert_int_equal(run(sc, &odd, 0, map_odd, NULL), DC_GRID_FOUND);
    assert_true(handedness(sc, &odd, map_odd) > 0);
    assert_int_equal(match_truth(sc, &odd, map_odd), -1);
    free(sc);
}

static void test_mirrored_marker_board_stays_right_handed(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:10x10:25.4:marker");
    scene *sc = calloc(1, sizeof *sc);
    view vw = {800, 320, 240, 0, 20, 0, 10, 900, 1};
    add_board(sc, &t, &vw, 25.4, 0, 0, NULL, 0);
    int32_t map[100];
    assert_int_equal(run(sc, &t, 0, map, NULL), DC_GRID_FOUND);
    assert_int_equal(sc->truth[map[0]], 0); /* the marker is still the origin */
    assert_true(handedness(sc, &t, map) > 0);
    assert_int_equal(match_truth(sc, &t, map), -1); /* so it cannot equal the mirrored truth */
    free(sc);
}

/* Random blobs that do not overlap any blob already in the scene: real
 * candidates come from disjoint edge contours. */
static void add_clutter(scene *sc, int n, double min_d, double max_d)
{
    for (int i = 0; i < n; i++) {
        double u = urand() * 1280, v = urand() * 960, d = min_d + urand() * (max_d - min_d);
        int overlaps = 0;
        for (uint32_t j = 0; j < sc->count && !overlaps; j++) {
            double du = sc->blobs[j].u / 65536.0 - u, dv = sc->blobs[j].v / 65536.0 - v;
            double reach = (sc->blobs[j].major / 65536.0 + d) / 2;
            overlaps = du * du + dv * dv < reach * reach;
        }
        if (!overlaps)
            add_blob(sc, u, v, d, (uint16_t)(40 + urand() * 150), -1);
    }
}

static int skip_none(int r, int c)
{
    (void)r;
    (void)c;
    return 0;
}

static void test_clutter_and_second_board_are_rejected(void **state)
{
    (void)state;
    /* Dense clutter (up to 400 random blobs of 2-60 px), printed text and a
     * second, smaller board: a found grid must always be the right one, and
     * nearly every scene must be found. */
    dc_target t = dc_test_target("dots:10x8:25:d15");
    int found = 0, trials = 40;
    for (int trial = 0; trial < trials; trial++) {
        rng_state = 1000u + (uint32_t)trial * 7919u;
        scene *sc = calloc(1, sizeof *sc);
        view vw = {1000, 640, 480, -0.25, 20 + urand() * 30, urand() * 180, urand() * 360, 700, 0};
        add_board(sc, &t, &vw, 25, -150 + urand() * 100, urand() * 50, skip_none, 0);
        dc_target other = dc_test_target("dots:6x5:10");
        view vw2 = {1000, 1130, 600, 0, 10, 0, -10, 700, 0};
        add_board(sc, &other, &vw2, 10, 0, 0, NULL, -1);
        for (int i = 0; i < 30; i++)
            add_blob(sc, 300 + i * 9.0, 900 + (i % 3), 5 + (i % 4), 150, -1);
        add_clutter(sc, 400, 2, 60);
        shuffle(sc);
        int32_t map[80];
        dc_grid_status st = run(sc, &t, 0, map, NULL);
        if (st == DC_GRID_FOUND) {
            found++;
            if (match_truth(sc, &t, map) < 0)
                fail_msg("trial %d: found a wrong grid", trial);
        }
        free(sc);
    }
    assert_true(found >= trials * 9 / 10);

    /* Adversarial: thousands of dot-sized blobs everywhere, even on the
     * board's dots. Not finding the board is allowed; a wrong grid is not. */
    for (int trial = 0; trial < 5; trial++) {
        rng_state = 77u + (uint32_t)trial;
        scene *sc = calloc(1, sizeof *sc);
        view vw = {1000, 640, 480, -0.25, 30, 30, 15 + trial * 40, 700, 0};
        add_board(sc, &t, &vw, 25, 0, 0, NULL, 0);
        for (int i = 0; i < 4000; i++)
            add_blob(sc, urand() * 1280, urand() * 960, 3 + urand() * 10, 120, -1);
        shuffle(sc);
        int32_t map[80];
        if (run(sc, &t, 0, map, NULL) == DC_GRID_FOUND && match_truth(sc, &t, map) < 0)
            fail_msg("dense trial %d: found a wrong grid", trial);
        free(sc);
    }
}

static void test_two_identical_boards_give_one_whole_board(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:6x5:25");
    scene *sc = calloc(1, sizeof *sc);
    view vw = {1000, 640, 480, 0, 20, 0, 5, 900, 0};
    add_board(sc, &t, &vw, 25, -220, 0, NULL, 0);   /* truth 0..29 */
    add_board(sc, &t, &vw, 25, 220, 40, NULL, 100); /* truth 100..129 */
    shuffle(sc);
    int32_t map[30];
    assert_int_equal(run(sc, &t, 0, map, NULL), DC_GRID_FOUND);
    int base = sc->truth[map[0]] >= 100 ? 100 : 0;
    for (int k = 0; k < 30; k++) /* all from one board, upright */
        assert_int_equal(sc->truth[map[k]], base + k);
    free(sc);
}

static int skip_one(int r, int c) { return r == 4 && c == 6; }
static int skip_lower_half(int r, int c)
{
    (void)c;
    return r >= 5;
}
static int skip_upper_half(int r, int c)
{
    (void)c;
    return r < 5;
}

static void test_missing_dot_gives_partial_only_when_asked(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:10x10:25.4:marker");
    scene *sc = calloc(1, sizeof *sc);
    view vw = {800, 320, 240, 0, 25, 0, 100, 900, 0};
    add_board(sc, &t, &vw, 25.4, 0, 0, skip_one, 0);
    shuffle(sc);
    int32_t map[100];
    assert_int_equal(run(sc, &t, 0, map, NULL), DC_GRID_NO_GRID);
    dc_grid_result res;
    assert_int_equal(run(sc, &t, 1, map, &res), DC_GRID_PARTIAL);
    assert_int_equal(res.matched, 99);
    for (int k = 0; k < 100; k++) {
        if (k == 4 * 10 + 6)
            assert_int_equal(map[k], -1);
        else
            assert_int_equal(sc->truth[map[k]], k);
    }
    free(sc);
}

static void test_half_board_needs_the_marker(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:10x10:25.4:marker");
    dc_target plain = dc_test_target("dots:10x10:25.4");
    scene *sc = calloc(1, sizeof *sc);
    view vw = {800, 320, 240, 0, 25, 0, 200, 900, 0};
    add_board(sc, &t, &vw, 25.4, 0, 0, skip_lower_half, 0);
    shuffle(sc);
    int32_t map[100];
    dc_grid_result res;
    assert_int_equal(run(sc, &t, 1, map, &res), DC_GRID_PARTIAL);
    assert_int_equal(res.matched, 50);
    for (int k = 0; k < 100; k++)
        if (map[k] >= 0)
            assert_int_equal(sc->truth[map[k]], k);
    /* the same half on a plain board cannot be placed */
    assert_int_equal(run(sc, &plain, 1, map, NULL), DC_GRID_AMBIGUOUS);
    free(sc);

    /* the half without the marker cannot be placed either */
    sc = calloc(1, sizeof *sc);
    add_board(sc, &t, &vw, 25.4, 0, 0, skip_upper_half, 0);
    assert_int_not_equal(run(sc, &t, 1, map, NULL), DC_GRID_PARTIAL);
    assert_int_not_equal(run(sc, &t, 0, map, NULL), DC_GRID_FOUND);
    free(sc);
}

static void test_bad_inputs(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:10x8:25");
    scene *sc = calloc(1, sizeof *sc);
    add_board(sc, &t, &upright, 25, 0, 0, NULL, 0);
    int32_t map[80];
    dc_arena arena;
    dc_arena_init(&arena, arena_buf, 256);
    assert_int_equal(dc_grid_order(sc->blobs, sc->count, &t, NULL, 0, &arena, map, NULL), DC_GRID_E_ARENA);
    assert_int_equal(arena.used, 0);
    dc_arena_init(&arena, arena_buf, sizeof arena_buf);
    assert_int_equal(dc_grid_order(NULL, 5, &t, NULL, 0, &arena, map, NULL), DC_GRID_E_INPUT);
    assert_int_equal(dc_grid_order(sc->blobs, 0, &t, NULL, 0, &arena, map, NULL), DC_GRID_NO_GRID);
    dc_target broken = t;
    broken.cols = 0;
    assert_int_equal(dc_grid_order(sc->blobs, sc->count, &broken, NULL, 0, &arena, map, NULL), DC_GRID_E_INPUT);
    /* candidates no frame can hold, or without size */
    dc_blob saved = sc->blobs[3];
    sc->blobs[3].u = INT32_MAX;
    assert_int_equal(dc_grid_order(sc->blobs, sc->count, &t, NULL, 0, &arena, map, NULL), DC_GRID_E_INPUT);
    sc->blobs[3] = saved;
    sc->blobs[5].minor = 0;
    assert_int_equal(dc_grid_order(sc->blobs, sc->count, &t, NULL, 0, &arena, map, NULL), DC_GRID_E_INPUT);
    sc->blobs[5] = sc->blobs[6];
    /* a board larger than the lattice in view */
    dc_target big = dc_test_target("dots:12x8:25");
    int32_t map_big[96];
    assert_int_equal(dc_grid_order(sc->blobs, sc->count, &big, NULL, 0, &arena, map_big, NULL), DC_GRID_NO_GRID);
    free(sc);
}

/* Random candidate lists, including degenerate ones (duplicates, collinear
 * rows, tiny and huge blobs): never a crash, never scratch left behind. */
static void test_random_candidates_are_safe(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:5x4:10");
    scene *sc = calloc(1, sizeof *sc);
    int32_t map[20];
    for (int trial = 0; trial < 200; trial++) {
        sc->count = 0;
        uint32_t n = (uint32_t)(urand() * 300);
        for (uint32_t i = 0; i < n; i++) {
            double u = urand() * 200, v = (trial % 3 == 0) ? 50.0 : urand() * 200; /* some all on one line */
            if (i > 0 && urand() < 0.2) { /* duplicates */
                u = sc->blobs[i - 1].u / 65536.0;
                v = sc->blobs[i - 1].v / 65536.0;
            }
            add_blob(sc, u, v, 0.01 + urand() * 40, (uint16_t)(urand() * 300), -1);
        }
        dc_grid_result res;
        dc_grid_status st = run(sc, &t, trial & 1, map, &res);
        assert_true(st <= DC_GRID_AMBIGUOUS);
        assert_true(res.matched <= 20);
    }
    free(sc);
}

/* ---- coded boards: partial views located by their code ---- */

static int win_r0, win_r1, win_c0, win_c1; /* the part of the board in view, inclusive */
static int outside_window(int r, int c)
{
    return r < win_r0 || r > win_r1 || c < win_c0 || c > win_c1 || c == seam_col;
}

/* Every emitted dot has its true index; returns how many were emitted. */
static uint32_t check_indices(const scene *sc, const dc_target *t, const int32_t *map)
{
    uint32_t n = 0;
    for (uint32_t k = 0; k < dc_target_dot_count(t); k++) {
        if (map[k] < 0)
            continue;
        if (sc->truth[map[k]] != (int32_t)k)
            fail_msg("board dot %u given the candidate of dot %d", k, sc->truth[map[k]]);
        n++;
    }
    return n;
}

static dc_grid_status coded_view(const dc_target *t, const view *vw, int r0, int r1, int c0, int c1,
                                 int32_t *map, uint32_t *emitted)
{
    static scene sc;
    sc.count = 0;
    win_r0 = r0;
    win_r1 = r1;
    win_c0 = c0;
    win_c1 = c1;
    add_board(&sc, t, vw, 25, 0, 0, outside_window, 0);
    shuffle(&sc);
    dc_grid_result res;
    dc_grid_status st = run(&sc, t, 1, map, &res);
    *emitted = check_indices(&sc, t, map);
    return st;
}

static void test_coded_partial_views_at_all_rotations(void **state)
{
    (void)state;
    static int32_t map[600];
    dc_target t = dc_test_target("dots:30x20:25:d10:coded");
    const double spins[] = {0, 90, 180, 270, 37, -128};
    for (int k = 0; k < 6; k++) {
        view vw = {900, 640, 480, -0.25, 40, 20 + 30 * k, spins[k], 700, 0};
        uint32_t emitted;
        /* a 7 x 6 part of the board: 42 dots, no orientation cue but the code */
        dc_grid_status st = coded_view(&t, &vw, 3 + k, 8 + k, 11 + k, 17 + k, map, &emitted);
        if (st != DC_GRID_PARTIAL || emitted != 42)
            fail_msg("spin %g: status %d, %u dots", spins[k], st, emitted);
    }
    /* the whole board is FOUND, in the code's orientation whatever the spin */
    for (int k = 0; k < 4; k++) {
        view vw = {420, 640, 480, -0.1, 30, 45, 90.0 * k + 10, 1100, 0};
        uint32_t emitted;
        assert_int_equal(coded_view(&t, &vw, 0, 19, 0, 29, map, &emitted), DC_GRID_FOUND);
        assert_int_equal(emitted, 600);
    }
}

static void test_coded_one_misread_dot_does_not_relocate(void **state)
{
    (void)state;
    static int32_t map[600];
    dc_target t = dc_test_target("dots:30x20:25:d10:coded");
    view vw = {900, 640, 480, -0.2, 35, 60, 20, 700, 0};
    uint32_t emitted;
    for (int k = 0; k < 4; k++) {
        misread_row = 6 + k / 2;
        misread_col = 14 + k % 2;
        dc_grid_status st = coded_view(&t, &vw, 4, 10, 11, 18, map, &emitted);
        misread_row = misread_col = -1;
        /* every window holding it stops reading; the others still agree */
        assert_int_equal(st, DC_GRID_PARTIAL);
        assert_int_equal(emitted, 56);
    }
}

static void test_coded_too_few_dots_give_no_view(void **state)
{
    (void)state;
    static int32_t map[600];
    dc_target t = dc_test_target("dots:30x20:25:d10:coded");
    view vw = {900, 640, 480, 0, 10, 0, 15, 700, 0};
    uint32_t emitted;
    /* 4 x 4: one window, 16 dots */
    assert_int_equal(coded_view(&t, &vw, 5, 8, 5, 8, map, &emitted), DC_GRID_NO_GRID);
    assert_int_equal(emitted, 0);
    /* 12 x 4: 48 dots and nine windows, but only 3 pitches across */
    assert_int_equal(coded_view(&t, &vw, 5, 8, 5, 16, map, &emitted), DC_GRID_NO_GRID);
    assert_int_equal(emitted, 0);
    /* 5 x 5: 25 dots spanning 4 pitches both ways, four windows: enough */
    assert_int_equal(coded_view(&t, &vw, 5, 9, 5, 9, map, &emitted), DC_GRID_PARTIAL);
    assert_int_equal(emitted, 25);
    /* a partial view is NO_GRID when partial views were not asked for */
    static scene sc;
    sc.count = 0;
    add_board(&sc, &t, &vw, 25, 0, 0, outside_window, 0);
    dc_grid_result res;
    assert_int_equal(run(&sc, &t, 0, map, &res), DC_GRID_NO_GRID);
    for (int k = 0; k < 600; k++)
        assert_int_equal(map[k], -1);
}

static void test_coded_off_by_one_is_caught(void **state)
{
    (void)state;
    static int32_t map[600];
    dc_target t = dc_test_target("dots:30x20:25:d10:coded");
    const double spins[] = {0, 100, 200};
    for (int k = 0; k < 3; k++) {
        view vw = {900, 640, 480, -0.15, 25, 10, spins[k], 800, 0};
        uint32_t emitted;
        /* column 13 is gone and the columns after it close the gap: a smooth
         * lattice whose right part is one column off */
        seam_col = 13;
        dc_grid_status st = coded_view(&t, &vw, 4, 11, 8, 19, map, &emitted);
        seam_col = -1;
        /* check_indices has failed already if any dot came out wrong */
        assert_true(st == DC_GRID_AMBIGUOUS || st == DC_GRID_NO_GRID);
        assert_int_equal(emitted, 0);
    }
}

DC_TEST_MAIN(
    cmocka_unit_test(test_upright_symmetric_follows_convention),
    cmocka_unit_test(test_upside_down_symmetric_is_reordered_upright),
    cmocka_unit_test(test_portrait_and_rolled_boards_keep_one_convention),
    cmocka_unit_test(test_strong_tilt_and_barrel_distortion),
    cmocka_unit_test(test_marker_fixes_orientation),
    cmocka_unit_test(test_asymmetric_staggering_fixes_orientation),
    cmocka_unit_test(test_mirrored_asymmetric_board_is_not_ordered),
    cmocka_unit_test(test_mirrored_marker_board_stays_right_handed),
    cmocka_unit_test(test_clutter_and_second_board_are_rejected),
    cmocka_unit_test(test_two_identical_boards_give_one_whole_board),
    cmocka_unit_test(test_missing_dot_gives_partial_only_when_asked),
    cmocka_unit_test(test_half_board_needs_the_marker),
    cmocka_unit_test(test_bad_inputs),
    cmocka_unit_test(test_random_candidates_are_safe),
    cmocka_unit_test(test_coded_partial_views_at_all_rotations),
    cmocka_unit_test(test_coded_one_misread_dot_does_not_relocate),
    cmocka_unit_test(test_coded_too_few_dots_give_no_view),
    cmocka_unit_test(test_coded_off_by_one_is_caught))
