/* Dot candidates end to end: precision against the test renderer's exact
 * ellipses, polarity, size limits, arena use, and the bad frames. */
#include "tests/c/test_util.h"

#include "firmware/vision/blobs.h"
#include "tests/c/vision/blobs_synth.h"

#define MAX_BLOBS 256

static dc_blob blobs[MAX_BLOBS];

typedef struct {
    uint8_t *pixels;
    void *arena_mem;
    dc_arena arena;
    dc_image img;
    size_t arena_bytes;
} frame;

static void frame_open(frame *f, int w, int h)
{
    f->pixels = calloc((size_t)w * h, 1);
    f->arena_bytes = dc_find_blobs_arena_bytes(w, h, MAX_BLOBS);
    f->arena_mem = malloc(f->arena_bytes);
    assert_non_null(f->pixels);
    assert_non_null(f->arena_mem);
    dc_arena_init(&f->arena, f->arena_mem, f->arena_bytes);
    assert_int_equal(dc_image_init(&f->img, w, h, w, f->pixels), 0);
}

static void frame_close(frame *f)
{
    free(f->pixels);
    free(f->arena_mem);
}

static int nearest(const dc_blob *b, int n, double u, double v, double *dist)
{
    int best = -1;
    double bd = 1e30;
    for (int i = 0; i < n; i++) {
        double du = b[i].u / 65536.0 - u, dv = b[i].v / 65536.0 - v;
        double d = syn_sqrt(du * du + dv * dv);
        if (d < bd) {
            bd = d;
            best = i;
        }
    }
    *dist = bd;
    return best;
}

/* Dots of radius 4 to 40 px, tilted (axis ratio down to 0.6) and turned,
 * under blur 0.8, noise sigma 2 and uneven light. */
static int board_scene(syn_ellipse *e, int w, int h)
{
    static const double radii[] = {4, 5, 6, 8, 10, 12, 16, 20, 25, 30, 35, 40};
    int n = 0;
    syn_rng rng = {42};
    double x = 10, y = 10, row_h = 0;
    for (int k = 0; k < 24; k++) {
        double r = radii[k % 12];
        if (x + 2 * r + 14 > w) {
            x = 10;
            y += row_h + 14;
            row_h = 0;
        }
        if (y + 2 * r + 14 > h)
            break;
        e[n].a = r;
        e[n].b = r * (0.6 + 0.4 * syn_uniform(&rng));
        e[n].theta = SYN_PI * syn_uniform(&rng);
        e[n].cx = x + r + 2 + syn_uniform(&rng);
        e[n].cy = y + r + 2 + syn_uniform(&rng);
        x += 2 * r + 16;
        row_h = 2 * r + 4 > row_h ? 2 * r + 4 : row_h;
        n++;
    }
    return n;
}

static void every_dot_is_found_to_a_few_hundredths(void **state)
{
    (void)state;
    frame f;
    frame_open(&f, 640, 480);
    syn_ellipse e[32];
    int n = board_scene(e, 640, 480);
    assert_true(n >= 20);
    syn_scene sc = {210, 40, 0.8, 2.0, 0.3, 7};
    assert_int_equal(syn_render(f.pixels, 640, 480, e, n, &sc), 0);
    dc_blob_stats st;
    int32_t found = dc_find_blobs_ex(&f.img, NULL, &f.arena, blobs, MAX_BLOBS, &st);
    assert_int_equal(found, n); /* no dot missed, nothing else taken */
    assert_int_equal(f.arena.used, 0);
    assert_true(st.arena_peak <= f.arena_bytes);
    assert_true(st.low2 > 0 && st.high2 > st.low2 && st.noise2 > 0);
    double sum2 = 0;
    for (int k = 0; k < n; k++) {
        double d;
        int i = nearest(blobs, found, e[k].cx, e[k].cy, &d);
        assert_true(i >= 0);
        sum2 += d * d;
        assert_true(d < 0.06);
        const dc_blob *b = &blobs[i];
        assert_int_equal(b->polarity, DC_POLARITY_DARK);
        assert_int_equal(b->clipped, 0);
        /* Axes: the gradient maximum of a blurred dot sits inside its edge, by
         * about sigma^2 / r (0.4 px at r = 4, 0.05 px at r = 40). */
        assert_true(syn_abs(b->major / 65536.0 - 2 * e[k].a) < 0.3 + 4.0 / e[k].a);
        assert_true(syn_abs(b->minor / 65536.0 - 2 * e[k].b) < 0.3 + 4.0 / e[k].b);
        assert_true(b->major / 65536.0 < 2 * e[k].a);
        assert_true(b->major >= b->minor);
        if (e[k].b < 0.9 * e[k].a && e[k].a >= 8)
            assert_true(syn_angle_error(b->angle_deg / 65536.0, e[k].theta * 180 / SYN_PI) < 3.0);
        /* 170 grey levels under +-15% light, less for the smallest dots' blurred cores. */
        assert_true(b->contrast > 110 && b->contrast < 200);
        assert_true(b->residual < 65536 / 10);
        assert_true(b->edge_points >= 4 * e[k].b);
    }
    double rms = syn_sqrt(sum2 / n);
    printf("blobs: %d dots, centre RMS %.4f px\n", n, rms);
    assert_true(rms < 0.02);
    frame_close(&f);
}

static void polarity_is_measured_and_filtered(void **state)
{
    (void)state;
    frame f;
    frame_open(&f, 320, 240);
    syn_ellipse e[4] = {{60.3, 60.7, 20, 15, 0.4, }, {160.5, 70.2, 12, 12, 0}, {250.1, 150.9, 30, 24, 2.0}, {80.8, 180.4, 9, 7, 1.0}};
    syn_scene sc = {40, 200, 0.8, 2.0, 0.0, 3}; /* light dots on a dark board */
    assert_int_equal(syn_render(f.pixels, 320, 240, e, 4, &sc), 0);
    assert_int_equal(dc_find_blobs(&f.img, NULL, &f.arena, blobs, MAX_BLOBS), 4);
    for (int i = 0; i < 4; i++)
        assert_int_equal(blobs[i].polarity, DC_POLARITY_LIGHT);
    dc_blob_params dark = {DC_POLARITY_DARK, 0, 0}, light = {DC_POLARITY_LIGHT, 0, 0};
    dc_blob_stats st;
    assert_int_equal(dc_find_blobs_ex(&f.img, &dark, &f.arena, blobs, MAX_BLOBS, &st), 0);
    assert_int_equal(st.rejected_polarity, 4);
    assert_int_equal(dc_find_blobs(&f.img, &light, &f.arena, blobs, MAX_BLOBS), 4);
    frame_close(&f);
}

static void size_limits_and_the_output_cap_hold(void **state)
{
    (void)state;
    frame f;
    frame_open(&f, 320, 240);
    syn_ellipse e[3] = {{60.3, 60.7, 6, 6, 0}, {160.5, 70.2, 15, 14, 0.3}, {250.1, 150.9, 40, 35, 1.1}};
    syn_scene sc = {200, 50, 0.8, 1.0, 0.0, 5};
    assert_int_equal(syn_render(f.pixels, 320, 240, e, 3, &sc), 0);
    assert_int_equal(dc_find_blobs(&f.img, NULL, &f.arena, blobs, MAX_BLOBS), 3);
    dc_blob_params mid = {DC_POLARITY_ANY, 10, 20};
    assert_int_equal(dc_find_blobs(&f.img, &mid, &f.arena, blobs, MAX_BLOBS), 1);
    assert_true(syn_abs(blobs[0].u / 65536.0 - 160.5) < 0.05);
    dc_blob_stats st;
    assert_int_equal(dc_find_blobs_ex(&f.img, NULL, &f.arena, blobs, 2, &st), 2);
    assert_int_equal(st.dropped_cap, 1);
    frame_close(&f);
}

static void a_dot_of_radius_150_is_found(void **state)
{
    (void)state;
    frame f;
    frame_open(&f, 400, 400);
    syn_ellipse e = {199.4, 201.7, 150, 120, 0.7};
    syn_scene sc = {200, 60, 1.5, 2.0, 0.2, 9};
    assert_int_equal(syn_render(f.pixels, 400, 400, &e, 1, &sc), 0);
    assert_int_equal(dc_find_blobs(&f.img, NULL, &f.arena, blobs, MAX_BLOBS), 1);
    assert_true(syn_abs(blobs[0].u / 65536.0 - e.cx) < 0.03);
    assert_true(syn_abs(blobs[0].v / 65536.0 - e.cy) < 0.03);
    assert_true(syn_abs(blobs[0].major / 65536.0 - 300) < 1.0);
    frame_close(&f);
}

static void bad_frames_get_a_clear_answer(void **state)
{
    (void)state;
    frame f;
    frame_open(&f, 160, 120);
    dc_blob_stats st;
    memset(f.pixels, 128, 160 * 120); /* blank */
    assert_int_equal(dc_find_blobs_ex(&f.img, NULL, &f.arena, blobs, MAX_BLOBS, &st), 0);
    assert_int_equal(st.edge_pixels, 0);
    memset(f.pixels, 255, 160 * 120); /* saturated */
    assert_int_equal(dc_find_blobs_ex(&f.img, NULL, &f.arena, blobs, MAX_BLOBS, &st), 0);
    assert_int_equal(st.edge_pixels, 0);
    syn_scene noise = {120, 120, 0, 10, 0, 4}; /* no board, only noise */
    assert_int_equal(syn_render(f.pixels, 160, 120, NULL, 0, &noise), 0);
    assert_int_equal(dc_find_blobs(&f.img, NULL, &f.arena, blobs, MAX_BLOBS), 0);
    /* Half a board: dots the frame's edge cuts are dropped, however little
     * of them is missing (their centre cannot be measured). */
    syn_ellipse half[5] = {{-3, 60, 15, 15, 0},
                           {60.2, 60.6, 15, 15, 0},
                           {163, 40, 12, 12, 0},
                           {100.7, 125, 14, 10, 0.3},
                           {150.4, 95.3, 12, 11, 0.5}};
    syn_scene sc = {200, 50, 0.8, 2, 0, 8};
    assert_int_equal(syn_render(f.pixels, 160, 120, half, 5, &sc), 0);
    assert_int_equal(dc_find_blobs_ex(&f.img, NULL, &f.arena, blobs, MAX_BLOBS, &st), 1);
    double d;
    int whole = nearest(blobs, 1, 60.2, 60.6, &d);
    assert_true(whole == 0 && d < 0.05);
    assert_int_equal(blobs[whole].clipped, 0);
    assert_true(st.rejected_clipped >= 2);
    /* Dots by the edge, on every side: measured with their outline 0.5 and
     * 2 px from the frame's edge (half a pixel beyond the outermost pixel
     * centre), dropped when the frame cuts 0.5, 1.5 or 4 px off them.
     * Rendered 8 px wider all round and cropped, so that the blur takes in
     * what lies beyond the frame, as a lens does. */
    enum { PAD = 8, BW = 160 + 2 * PAD, BH = 120 + 2 * PAD, KINDS = 5 };
    static uint8_t big[BW * BH];
    const double r = 8, gaps[KINDS] = {0.5, 2, -0.5, -1.5, -4};
    syn_ellipse edge[4 * KINDS];
    for (int k = 0; k < KINDS; k++) {
        double in = PAD + r - 0.5 + gaps[k], along = PAD + 12 + 24 * k;
        edge[4 * k + 0] = (syn_ellipse){in, along, r, r, 0};
        edge[4 * k + 1] = (syn_ellipse){BW - 1 - in, along, r, r, 0};
        edge[4 * k + 2] = (syn_ellipse){along + 20, in, r, r, 0};
        edge[4 * k + 3] = (syn_ellipse){along + 20, BH - 1 - in, r, r, 0};
    }
    assert_int_equal(syn_render(big, BW, BH, edge, 4 * KINDS, &sc), 0);
    for (int y = 0; y < 120; y++)
        memcpy(f.pixels + y * 160, big + (y + PAD) * BW + PAD, 160);
    for (int k = 0; k < 4 * KINDS; k++) {
        edge[k].cx -= PAD;
        edge[k].cy -= PAD;
    }
    int32_t n_edge = dc_find_blobs_ex(&f.img, NULL, &f.arena, blobs, MAX_BLOBS, &st);
    assert_int_equal(n_edge, 8);
    for (int k = 0; k < 8; k++) {
        int i = nearest(blobs, n_edge, edge[k].cx, edge[k].cy, &d);
        assert_true(i >= 0 && d < 0.1);
    }
    assert_int_equal(st.rejected_clipped, 12);
    /* Too little arena for the frame. */
    dc_arena small;
    dc_arena_init(&small, f.arena_mem, f.arena_bytes / 2);
    assert_int_equal(dc_find_blobs(&f.img, NULL, &small, blobs, MAX_BLOBS), DC_BLOBS_E_ARENA);
    assert_int_equal(small.used, 0);
    assert_int_equal(dc_find_blobs(&f.img, NULL, NULL, blobs, MAX_BLOBS), DC_BLOBS_E_ARENA);
    dc_arena_init(&small, f.arena_mem, f.arena_bytes - 16);
    assert_int_equal(dc_find_blobs(&f.img, NULL, &small, blobs, MAX_BLOBS), DC_BLOBS_E_ARENA);
    /* Invalid views. */
    dc_image bad = f.img;
    bad.data = NULL;
    assert_int_equal(dc_find_blobs(&bad, NULL, &f.arena, blobs, MAX_BLOBS), DC_BLOBS_E_IMAGE);
    bad = f.img;
    bad.stride = 100;
    assert_int_equal(dc_find_blobs(&bad, NULL, &f.arena, blobs, MAX_BLOBS), DC_BLOBS_E_IMAGE);
    bad = f.img;
    bad.width = 0;
    assert_int_equal(dc_find_blobs(&bad, NULL, &f.arena, blobs, MAX_BLOBS), DC_BLOBS_E_IMAGE);
    assert_int_equal(dc_find_blobs(NULL, NULL, &f.arena, blobs, MAX_BLOBS), DC_BLOBS_E_IMAGE);
    assert_int_equal(dc_find_blobs(&f.img, NULL, &f.arena, NULL, 4), DC_BLOBS_E_IMAGE);
    /* A 1x1 frame and a 7x7 one: valid, nothing to find. */
    uint8_t one = 7, tiny[49] = {0};
    tiny[24] = 255;
    dc_image img1;
    assert_int_equal(dc_image_init(&img1, 1, 1, 1, &one), 0);
    assert_int_equal(dc_find_blobs(&img1, NULL, &f.arena, blobs, MAX_BLOBS), 0);
    assert_int_equal(dc_image_init(&img1, 7, 7, 7, tiny), 0);
    assert_int_equal(dc_find_blobs(&img1, NULL, &f.arena, blobs, MAX_BLOBS), 0);
    assert_int_equal(dc_find_blobs_arena_bytes(0, 10, 1), 0);
    frame_close(&f);
}

static void arena_fits_the_budget_and_the_largest_frames(void **state)
{
    (void)state;
    /* The detector's memory budget: 8 MiB beyond the frame at 2592 x 1944. */
    size_t need = dc_find_blobs_arena_bytes(2592, 1944, 4096);
    printf("arena for 2592x1944: %zu bytes (%.2f per pixel)\n", need, (double)need / (2592.0 * 1944.0));
    assert_true(need <= 8u * 1024 * 1024);
    /* A 4096 x 3072 frame with one dot, in exactly the arena it asks for. */
    frame f;
    frame_open(&f, 4096, 3072);
    memset(f.pixels, 190, (size_t)4096 * 3072);
    enum { P = 160 };
    static uint8_t patch[P * P];
    syn_ellipse e = {80.3, 79.6, 50, 40, 0.2};
    syn_scene sc = {190, 30, 1.0, 2.0, 0, 2};
    assert_int_equal(syn_render(patch, P, P, &e, 1, &sc), 0);
    for (int y = 0; y < P; y++)
        memcpy(f.pixels + (size_t)(2980 + y - 80) * 4096 + 4000 - 80, patch + y * P, P);
    dc_blob_stats st;
    assert_int_equal(dc_find_blobs_ex(&f.img, NULL, &f.arena, blobs, MAX_BLOBS, &st), 1);
    assert_true(syn_abs(blobs[0].u / 65536.0 - (4000 - 80 + 80.3)) < 0.05);
    assert_true(syn_abs(blobs[0].v / 65536.0 - (2980 - 80 + 79.6)) < 0.05);
    assert_true(st.arena_peak <= f.arena_bytes);
    assert_true(st.arena_peak >= (size_t)4096 * 3072);
    frame_close(&f);
}

DC_TEST_MAIN(
    cmocka_unit_test(every_dot_is_found_to_a_few_hundredths),
    cmocka_unit_test(polarity_is_measured_and_filtered),
    cmocka_unit_test(size_limits_and_the_output_cap_hold),
    cmocka_unit_test(a_dot_of_radius_150_is_found),
    cmocka_unit_test(bad_frames_get_a_clear_answer),
    cmocka_unit_test(arena_fits_the_budget_and_the_largest_frames))
