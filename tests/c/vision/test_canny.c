/* Canny: direction buckets, adaptive thresholds, thin edges on a disc,
 * hysteresis with and without stack overflow. */
#include "tests/c/test_util.h"

#include "firmware/vision/canny.h"
#include "tests/c/vision/blobs_synth.h"

static uint8_t arena_buf[1 << 20];

static void direction_buckets_split_at_22_5_degrees(void **state)
{
    (void)state;
    assert_int_equal(dc_canny_direction(100, 0), DC_DIR_X);
    assert_int_equal(dc_canny_direction(-100, 41), DC_DIR_X);  /* 22.29 deg */
    assert_int_equal(dc_canny_direction(100, 42), DC_DIR_DIAG); /* 22.78 deg */
    assert_int_equal(dc_canny_direction(-100, -100), DC_DIR_DIAG);
    assert_int_equal(dc_canny_direction(100, -100), DC_DIR_ANTI);
    assert_int_equal(dc_canny_direction(-100, 100), DC_DIR_ANTI);
    assert_int_equal(dc_canny_direction(41, 100), DC_DIR_Y);
    assert_int_equal(dc_canny_direction(42, -100), DC_DIR_ANTI);
    assert_int_equal(dc_canny_direction(0, -5), DC_DIR_Y);
    int32_t dx, dy;
    dc_canny_step(DC_DIR_ANTI, &dx, &dy);
    assert_true(dx == -1 && dy == 1);
}

static void thresholds_follow_the_noise_level(void **state)
{
    (void)state;
    enum { W = 320, H = 240 };
    static uint8_t img_px[W * H];
    dc_image img;
    assert_int_equal(dc_image_init(&img, W, H, W, img_px), 0);
    dc_arena arena;
    dc_arena_init(&arena, arena_buf, sizeof arena_buf);
    dc_canny_thresholds th;
    memset(img_px, 128, sizeof img_px);
    assert_int_equal(dc_canny_thresholds_estimate(&img, &arena, &th), 0);
    uint32_t floor_low2 = th.low2;
    assert_int_equal(th.noise2, 0);
    assert_true(th.high2 >= 4 * th.low2);
    assert_int_equal(arena.used, 0);

    /* sigma = 6: each gradient component has variance 36 * 700 (sum of the
     * squared kernel weights), so the mean squared magnitude is 50400. */
    syn_scene sc = {128, 128, 0, 6, 0, 3};
    assert_int_equal(syn_render(img_px, W, H, NULL, 0, &sc), 0);
    assert_int_equal(dc_canny_thresholds_estimate(&img, &arena, &th), 0);
    assert_true(th.noise2 > 50400 * 6 / 10 && th.noise2 < 50400 * 14 / 10);
    assert_true(th.low2 > floor_low2);
    assert_true(th.high2 >= 4 * th.low2);

    /* Too small an arena for the row scratch. */
    dc_arena tiny;
    dc_arena_init(&tiny, arena_buf, 64);
    assert_int_equal(dc_canny_thresholds_estimate(&img, &tiny, &th), -1);
}

/* The edges of a rendered scene, found as the detector finds them: the
 * thresholds estimated from the image, then the edge map, every byte of
 * which must be written (it starts as 0xEE), and the arena left as it was. */
static void edges_of_scene(uint8_t *img_px, int w, int h, const syn_ellipse *e, int n, const syn_scene *sc,
                           uint8_t *edges, uint8_t *active)
{
    assert_int_equal(syn_render(img_px, w, h, e, n, sc), 0);
    dc_image img;
    assert_int_equal(dc_image_init(&img, w, h, w, img_px), 0);
    dc_arena arena;
    dc_arena_init(&arena, arena_buf, sizeof arena_buf);
    dc_canny_thresholds th;
    assert_int_equal(dc_canny_thresholds_estimate(&img, &arena, &th), 0);
    memset(edges, 0xEE, (size_t)w * (size_t)h);
    assert_int_equal(dc_canny_edges(&img, &th, &arena, edges, active), 0);
    assert_int_equal(arena.used, 0);
}

/* A disc whose outline comes within half a pixel of each side of the frame
 * still leaves its ridge on the second row or column there, around its
 * tangent point: the outermost pixels carry no edge, the next line does. */
static void edges_reach_the_second_line_from_the_frame(void **state)
{
    (void)state;
    enum { W = 64, H = 48 };
    static uint8_t img_px[W * H], edges[W * H];
    static uint8_t active[((W + 31) / 32) * H];
    const double r = 10, in = r - 0.5 + 0.5; /* outline 0.5 px from the frame's edge */
    syn_ellipse e[4] = {
        {in, 20.3, r, r, 0}, {W - 1 - in, 27.6, r, r, 0}, {31.2, in, r, r, 0}, {33.7, H - 1 - in, r, r, 0}};
    syn_scene sc = {200, 50, 0.8, 0, 0, 1};
    for (int k = 0; k < 4; k++) {
        edges_of_scene(img_px, W, H, &e[k], 1, &sc, edges, active);
        int on_line = 0;
        for (int i = -2; i <= 2; i++) {
            int x = k == 0 ? 1 : k == 1 ? W - 2 : (int)(e[k].cx + 0.5) + i;
            int y = k >= 2 ? (k == 2 ? 1 : H - 2) : (int)(e[k].cy + 0.5) + i;
            on_line += (edges[y * W + x] & DC_EDGE_CLASS_MASK) != 0;
        }
        assert_int_equal(on_line, 5);
        for (int y = 0; y < H; y++)
            for (int x = 0; x < W; x++)
                if (x == 0 || y == 0 || x == W - 1 || y == H - 1)
                    assert_int_equal(edges[y * W + x], 0);
    }
}

static void disc_edges_are_thin_and_on_the_circle(void **state)
{
    (void)state;
    enum { W = 96, H = 96 };
    static uint8_t img_px[W * H], edges[W * H];
    static uint8_t active[((W + 31) / 32) * H];
    syn_ellipse e = {47.3, 46.6, 20, 20, 0};
    syn_scene sc = {200, 50, 0.8, 0, 0, 1};
    edges_of_scene(img_px, W, H, &e, 1, &sc, edges, active);
    int edge_count = 0;
    for (int y = 0; y < H; y++) {
        for (int x = 0; x < W; x++) {
            uint8_t v = edges[y * W + x];
            if (x < DC_CANNY_MARGIN || y < DC_CANNY_MARGIN || x >= W - DC_CANNY_MARGIN || y >= H - DC_CANNY_MARGIN) {
                assert_int_equal(v, 0);
                continue;
            }
            if (v == 0)
                continue;
            assert_int_equal(v & ~(DC_EDGE_CLASS_MASK | DC_EDGE_DIR_MASK), 0);
            /* The gradient is radial: the bucket follows the radius's direction. */
            double rx = syn_abs(x - e.cx), ry = syn_abs(y - e.cy);
            uint32_t dir = (v & DC_EDGE_DIR_MASK) >> DC_EDGE_DIR_SHIFT;
            if (rx > 3 * ry)
                assert_int_equal(dir, DC_DIR_X);
            if (ry > 3 * rx)
                assert_int_equal(dir, DC_DIR_Y);
            double r = syn_sqrt((x - e.cx) * (x - e.cx) + (y - e.cy) * (y - e.cy));
            assert_true(r > 19.0 && r < 21.0);
            edge_count++;
            assert_true(active[y * dc_canny_active_stride(W) + (x >> DC_CANNY_BLOCK_SHIFT)] & (v & 3));
            /* Thin: the neighbours along the bucket direction are not edges. */
            int32_t dx, dy;
            dc_canny_step((v & DC_EDGE_DIR_MASK) >> DC_EDGE_DIR_SHIFT, &dx, &dy);
            assert_int_equal(edges[(y + dy) * W + x + dx], 0);
            assert_int_equal(edges[(y - dy) * W + x - dx], 0);
        }
    }
    /* A thin closed curve of radius 20 has between 4 sqrt(2) r = 113 (8-connected)
     * and 8 r = 160 (4-connected) pixels; anything thicker would exceed that. */
    assert_true(edge_count > 105 && edge_count <= 160);
}

static void noise_alone_makes_almost_no_strong_edges(void **state)
{
    (void)state;
    enum { W = 200, H = 150 };
    static uint8_t img_px[W * H], edges[W * H];
    static uint8_t active[((W + 31) / 32) * H];
    syn_scene sc = {100, 100, 0, 8, 0.5, 11};
    edges_of_scene(img_px, W, H, NULL, 0, &sc, edges, active);
    int strong = 0;
    for (int i = 0; i < W * H; i++)
        strong += (edges[i] & DC_EDGE_CLASS_MASK) == DC_EDGE_STRONG;
    assert_true(strong < W * H / 2000);
}

/* A map with a strong seed, a weak chain attached to it, and an isolated
 * weak chain; hysteresis must promote exactly the attached one. */
static void build_map(uint8_t *m, uint8_t *active, int w, int h)
{
    memset(m, 0, (size_t)w * h);
    memset(active, 0, dc_canny_active_bytes(w, h));
    for (int x = 5; x < 55; x++) {
        m[10 * w + x] = DC_EDGE_WEAK;
        m[20 * w + x] = DC_EDGE_WEAK;
    }
    for (int y = 10; y < 30; y++) /* a diagonal-connected branch off chain one */
        m[y * w + 55 + (y - 10)] = DC_EDGE_WEAK;
    m[10 * w + 30] = DC_EDGE_STRONG;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++)
            active[y * dc_canny_active_stride(w) + (x >> DC_CANNY_BLOCK_SHIFT)] |= m[y * w + x] & 3;
}

static void hysteresis_promotes_connected_weak_pixels_only(void **state)
{
    (void)state;
    enum { W = 90, H = 40 };
    static uint8_t m[W * H], active[((W + 31) / 32) * H];
    uint32_t stack[256];
    build_map(m, active, W, H);
    uint32_t promoted = dc_canny_hysteresis(m, active, W, H, stack, 256);
    assert_int_equal(promoted, 49 + 20);
    for (int x = 5; x < 55; x++) {
        assert_int_equal(m[10 * W + x] & 3, DC_EDGE_STRONG);
        assert_int_equal(m[20 * W + x] & 3, DC_EDGE_WEAK);
    }
    assert_int_equal(m[29 * W + 74] & 3, DC_EDGE_STRONG);
    assert_true(active[29 * dc_canny_active_stride(W) + (74 >> DC_CANNY_BLOCK_SHIFT)] & DC_EDGE_STRONG);

    /* A stack of 2 entries overflows; the result must be the same. */
    static uint8_t m2[W * H], active2[((W + 31) / 32) * H];
    build_map(m2, active2, W, H);
    assert_int_equal(dc_canny_hysteresis(m2, active2, W, H, stack, 2), promoted);
    assert_memory_equal(m, m2, sizeof m);
    build_map(m2, active2, W, H);
    assert_int_equal(dc_canny_hysteresis(m2, active2, W, H, stack, 0), promoted);
    assert_memory_equal(m, m2, sizeof m);
}

static void tiny_frames_keep_their_outermost_pixels_free(void **state)
{
    (void)state;
    uint8_t px[6 * 5], edges[6 * 5], active[5];
    memset(px, 0, sizeof px);
    px[14] = 255;
    dc_image img;
    assert_int_equal(dc_image_init(&img, 6, 5, 6, px), 0);
    dc_arena arena;
    dc_arena_init(&arena, arena_buf, sizeof arena_buf);
    dc_canny_thresholds th;
    assert_int_equal(dc_canny_thresholds_estimate(&img, &arena, &th), 0);
    /* 6 x 5: edges may reach the second row and column, never the outermost */
    memset(edges, 0xEE, sizeof edges);
    assert_int_equal(dc_canny_edges(&img, &th, &arena, edges, active), 0);
    for (int y = 0; y < 5; y++)
        for (int x = 0; x < 6; x++)
            if (x == 0 || y == 0 || x == 5 || y == 4)
                assert_int_equal(edges[y * 6 + x], 0);
    /* 4 x 5: under the gradient's least width, no edges at all */
    assert_int_equal(dc_image_init(&img, 4, 5, 4, px), 0);
    memset(edges, 0xEE, sizeof edges);
    assert_int_equal(dc_canny_edges(&img, &th, &arena, edges, active), 0);
    for (size_t i = 0; i < 4 * 5; i++)
        assert_int_equal(edges[i], 0);
    dc_arena tiny;
    dc_arena_init(&tiny, arena_buf, 100);
    enum { W = 64, H = 16 };
    static uint8_t big[W * H], big_edges[W * H], big_active[2 * H];
    assert_int_equal(dc_image_init(&img, W, H, W, big), 0);
    assert_int_equal(dc_canny_edges(&img, &th, &tiny, big_edges, big_active), -1);
}

DC_TEST_MAIN(
    cmocka_unit_test(direction_buckets_split_at_22_5_degrees),
    cmocka_unit_test(thresholds_follow_the_noise_level),
    cmocka_unit_test(disc_edges_are_thin_and_on_the_circle),
    cmocka_unit_test(edges_reach_the_second_line_from_the_frame),
    cmocka_unit_test(noise_alone_makes_almost_no_strong_edges),
    cmocka_unit_test(hysteresis_promotes_connected_weak_pixels_only),
    cmocka_unit_test(tiny_frames_keep_their_outermost_pixels_free))
