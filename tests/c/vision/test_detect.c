/* The whole detector on drawn frames: a clean board is found and ordered at
 * the drawn centres, and every kind of bad frame gets a clear status and
 * reason instead of a crash. */
#include "tests/c/test_util.h"

#include "common/coded.h"
#include "firmware/vision/detect.h"
#include "tests/c/vision/grid_test_util.h"

#define W 640
#define H 480
#define BG 210
#define FG 40

static uint8_t frame[2048 * 1536]; /* the largest frame below */
static uint8_t arena_buf[8 << 20];

/* Fills a w x h frame with a left-to-right light ramp (uneven light). */
static void clear_frame(int32_t w, int32_t h)
{
    for (int32_t y = 0; y < h; y++)
        for (int32_t x = 0; x < w; x++)
            frame[y * w + x] = (uint8_t)(BG - 20 + (20 * x) / w);
}

/* A disk of radius r8 at (cx8, cy8), in 1/8 px, anti-aliased by 4x4
 * supersampling; pixel centres are at integer coordinates. */
static void draw_disk(int32_t w, int32_t h, int32_t cx8, int32_t cy8, int32_t r8)
{
    int32_t x0 = (cx8 - r8) / 8 - 1, x1 = (cx8 + r8) / 8 + 1, y0 = (cy8 - r8) / 8 - 1, y1 = (cy8 + r8) / 8 + 1;
    for (int32_t y = y0 < 0 ? 0 : y0; y <= y1 && y < h; y++)
        for (int32_t x = x0 < 0 ? 0 : x0; x <= x1 && x < w; x++) {
            int32_t inside = 0;
            for (int32_t i = 0; i < 4; i++)
                for (int32_t j = 0; j < 4; j++) {
                    int64_t dx = 8 * x + 2 * i - 3 - cx8, dy = 8 * y + 2 * j - 3 - cy8;
                    inside += dx * dx + dy * dy <= (int64_t)r8 * r8;
                }
            uint8_t *p = &frame[y * w + x];
            *p = (uint8_t)(*p - ((*p - FG) * inside) / 16);
        }
}

/* Board dot (row, col) centre in 1/8 px: origin (96.5, 80.25), pitch 44 px,
 * so centres are off the pixel grid. */
static int32_t dot_x8(int32_t col) { return 8 * 96 + 4 + col * 8 * 44; }
static int32_t dot_y8(int32_t row) { return 8 * 80 + 2 + row * 8 * 44; }

static void draw_board(int32_t w, int32_t h, const dc_target *t, int32_t max_row)
{
    for (int32_t r = 0; r < t->rows && r <= max_row; r++)
        for (int32_t c = 0; c < t->cols; c++) {
            int32_t r8 = 8 * 14 + (t->has_marker && r == 0 && c == 0 ? 8 * 10 : 0);
            draw_disk(w, h, dot_x8(c), dot_y8(r), r8);
        }
}

static int run(int32_t w, int32_t h, const dc_target *t, int partial, size_t arena_bytes, dc_dot *dots,
               dc_detect_result *res)
{
    dc_image img;
    assert_int_equal(dc_image_init(&img, w, h, w, frame), 0);
    dc_arena arena;
    dc_arena_init(&arena, arena_buf, arena_bytes);
    dc_detect_params p = {DC_POLARITY_ANY, (uint8_t)partial};
    int rc = dc_detect(&img, t, &p, &arena, dots, dc_target_dot_count(t), res);
    assert_int_equal(arena.used, 0);
    assert_true(res->arena_peak <= arena_bytes);
    return rc;
}

static size_t need(int32_t w, int32_t h, const dc_target *t)
{
    size_t n = dc_detect_arena_bytes(w, h, t);
    assert_true(n > 0 && n <= sizeof arena_buf);
    return n;
}

static void test_drawn_board_is_found_at_the_drawn_centres(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:12x8:10:marker");
    clear_frame(W, H);
    draw_board(W, H, &t, 99);
    dc_dot dots[96];
    dc_detect_result res;
    assert_int_equal(run(W, H, &t, 0, need(W, H, &t), dots, &res), 0);
    assert_int_equal(res.status, DC_DETECT_FOUND);
    assert_int_equal(res.reason, DC_REASON_NONE);
    assert_int_equal(res.dot_count, 96);
    assert_true(res.candidate_count >= 96);
    assert_true(res.arena_peak > 0);
    int64_t worst = 0;
    for (uint32_t i = 0; i < 96; i++) {
        assert_int_equal(dots[i].row, (int)(i / 12));
        assert_int_equal(dots[i].col, (int)(i % 12));
        /* drawn centre in Q16.16: x8 * 2^13 */
        int64_t du = (int64_t)dots[i].ellipse.u - (int64_t)dot_x8(dots[i].col) * 8192;
        int64_t dv = (int64_t)dots[i].ellipse.v - (int64_t)dot_y8(dots[i].row) * 8192;
        int64_t d = du < 0 ? -du : du;
        d = d > (dv < 0 ? -dv : dv) ? d : (dv < 0 ? -dv : dv);
        worst = d > worst ? d : worst;
    }
    assert_true(worst < DC_Q16_ONE / 10); /* within 0.1 px of the drawn centre */
    /* the marker is the larger dot at the origin */
    assert_true(dots[0].ellipse.major > dots[1].ellipse.major * 3 / 2);
}

static void test_frame_without_board(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:12x8:10");
    clear_frame(W, H);
    /* a few scattered dots of assorted sizes: candidates, but no lattice */
    draw_disk(W, H, 8 * 100, 8 * 100, 8 * 12);
    draw_disk(W, H, 8 * 300, 8 * 140, 8 * 20);
    draw_disk(W, H, 8 * 500, 8 * 400, 8 * 9);
    draw_disk(W, H, 8 * 200, 8 * 380, 8 * 30);
    dc_dot dots[96];
    dc_detect_result res;
    assert_int_equal(run(W, H, &t, 1, need(W, H, &t), dots, &res), -1);
    assert_int_equal(res.status, DC_DETECT_NOT_FOUND);
    assert_int_equal(res.reason, DC_REASON_NO_GRID);
    assert_int_equal(res.dot_count, 0);
    assert_true(res.candidate_count >= 3);
}

static void test_half_a_board(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:12x8:10:marker");
    clear_frame(W, H);
    draw_board(W, H, &t, 3); /* rows 0..3 only */
    dc_dot dots[96];
    dc_detect_result res;
    assert_int_equal(run(W, H, &t, 0, need(W, H, &t), dots, &res), -1);
    assert_int_equal(res.status, DC_DETECT_NOT_FOUND);
    assert_int_equal(res.reason, DC_REASON_NO_GRID);
    /* asked for parts: the marker places the half on the board */
    assert_int_equal(run(W, H, &t, 1, need(W, H, &t), dots, &res), 0);
    assert_int_equal(res.status, DC_DETECT_PARTIAL);
    assert_int_equal(res.dot_count, 48);
    for (uint32_t i = 0; i < res.dot_count; i++) {
        assert_int_equal(dots[i].row, (int)(i / 12));
        assert_int_equal(dots[i].col, (int)(i % 12));
    }
    /* without a marker the half's place on the board is unknown */
    dc_target plain = dc_test_target("dots:12x8:10");
    clear_frame(W, H);
    draw_board(W, H, &plain, 3);
    assert_int_equal(run(W, H, &plain, 1, need(W, H, &plain), dots, &res), -1);
    assert_int_equal(res.status, DC_DETECT_NOT_FOUND);
    assert_int_equal(res.reason, DC_REASON_AMBIGUOUS);
}

static void test_blank_and_saturated_frames(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:12x8:10");
    dc_dot dots[96];
    dc_detect_result res;
    const uint8_t levels[] = {0, 128, 255};
    for (size_t i = 0; i < sizeof levels; i++) {
        memset(frame, levels[i], (size_t)W * H);
        assert_int_equal(run(W, H, &t, 1, need(W, H, &t), dots, &res), -1);
        assert_int_equal(res.status, DC_DETECT_NOT_FOUND);
        assert_int_equal(res.reason, DC_REASON_NO_CONTRAST);
        assert_string_equal(dc_detect_reason_text(res.reason), "no contrast: blank or saturated frame");
    }
}

/* A small board of small dots on a clean background, every dot between the
 * points of the detector's sparse blank-frame check (one sample every
 * 2048 / 256 + 1 = 9 px across, 1536 / 256 + 1 = 7 px down): not "blank". */
static void test_small_board_between_the_blank_check_samples(void **state)
{
    (void)state;
    enum { BW = 2048, BH = 1536 };
    dc_target t = dc_test_target("dots:4x3:10");
    memset(frame, BG, (size_t)BW * BH);
    for (int32_t r = 0; r < 3; r++)
        for (int32_t c = 0; c < 4; c++) /* centres at (9 i + 4.5, 7 j + 3.5) px, pitch 63 px, radius 2.5 px */
            draw_disk(BW, BH, 4 + 8 * 9 * (100 + 7 * c) + 32, 4 + 8 * 7 * (100 + 9 * r) + 24, 20);
    for (int32_t y = 0; y < BH; y += 7)
        for (int32_t x = 0; x < BW; x += 9)
            assert_int_equal(frame[y * BW + x], BG); /* the samples see a blank frame */
    dc_dot dots[12];
    dc_detect_result res;
    assert_int_equal(run(BW, BH, &t, 0, need(BW, BH, &t), dots, &res), 0);
    assert_int_equal(res.status, DC_DETECT_FOUND);
    assert_int_equal(res.dot_count, 12);
}

static void test_one_pixel_frame(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:12x8:10");
    dc_dot dots[96];
    dc_detect_result res;
    frame[0] = 7;
    assert_int_equal(run(1, 1, &t, 0, need(W, H, &t), dots, &res), -1);
    assert_int_equal(res.status, DC_DETECT_NOT_FOUND);
    assert_int_equal(res.reason, DC_REASON_BAD_IMAGE);
}

static void test_frame_wider_than_the_arena(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:12x8:10");
    clear_frame(2 * W, H);
    dc_dot dots[96];
    dc_detect_result res;
    /* arena sized at start-up for 640 x 480, then a 1280 x 480 frame arrives */
    assert_int_equal(run(2 * W, H, &t, 0, need(W, H, &t), dots, &res), -1);
    assert_int_equal(res.status, DC_DETECT_NOT_FOUND);
    assert_int_equal(res.reason, DC_REASON_ARENA_TOO_SMALL);
    assert_true(need(2 * W, H, &t) > need(W, H, &t));
}

static void test_invalid_arguments(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:12x8:10");
    dc_dot dots[96];
    dc_detect_result res;
    dc_arena arena;
    dc_arena_init(&arena, arena_buf, sizeof arena_buf);
    dc_image img = {W, H, W - 1, frame}; /* stride below width */
    assert_int_equal(dc_detect(&img, &t, NULL, &arena, dots, 96, &res), -1);
    assert_int_equal(res.reason, DC_REASON_BAD_IMAGE);
    img.stride = W;
    assert_int_equal(dc_detect(&img, &t, NULL, &arena, dots, 95, &res), -1);
    assert_int_equal(res.reason, DC_REASON_BAD_ARGUMENT);
    dc_target bad = t;
    bad.rows = 1;
    assert_int_equal(dc_detect(&img, &bad, NULL, &arena, dots, 96, &res), -1);
    assert_int_equal(res.reason, DC_REASON_BAD_TARGET);
    assert_int_equal(dc_detect(NULL, &t, NULL, &arena, dots, 96, &res), -1);
    assert_int_equal(res.reason, DC_REASON_BAD_IMAGE);
    assert_int_equal(dc_detect_arena_bytes(0, 10, &t), 0);
    assert_int_equal(arena.used, 0);
}

/* Random small frames of every kind of content: a status, never a crash. */
static void test_random_frames_get_a_status(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:4x3:10");
    uint32_t rng = 99;
    dc_dot dots[12];
    for (int trial = 0; trial < 60; trial++) {
        rng = rng * 1664525u + 1013904223u;
        int32_t w = 1 + (int32_t)((rng >> 8) % 96), h = 1 + (int32_t)((rng >> 20) % 96);
        for (int32_t i = 0; i < w * h; i++) {
            rng = rng * 1664525u + 1013904223u;
            uint32_t noise = rng >> 24, stripes = (uint32_t)((i / w) * 37 % 256), binary = (rng >> 31) * 255u;
            frame[i] = (uint8_t)(trial % 3 == 0 ? noise : (trial % 3 == 1 ? stripes : binary));
        }
        dc_detect_result res;
        int rc = run(w, h, &t, trial & 1, need(96, 96, &t), dots, &res);
        assert_true(rc == 0 || rc == -1);
        assert_true(rc == 0 ? res.status != DC_DETECT_NOT_FOUND : res.status == DC_DETECT_NOT_FOUND);
        assert_true(res.dot_count <= 12);
        assert_true(strlen(dc_detect_reason_text(res.reason)) > 3);
    }
}

/* The camera sizes its arena at start-up for the largest board the protocol
 * allows (64 x 32 plain dots, firmware/app/app.c), so every coded board must
 * need no more at any frame size: the code's table and flags are smaller
 * than the candidates a 2048-dot board gets room for. */
static void test_coded_boards_fit_the_largest_boards_arena(void **state)
{
    (void)state;
    dc_target big = dc_test_target("dots:64x32:10");
    const int32_t sizes[4][2] = {{64, 48}, {640, 480}, {2592, 1944}, {8192, 8192}};
    for (int k = 0; k < 4; k++) {
        size_t limit = dc_detect_arena_bytes(sizes[k][0], sizes[k][1], &big);
        for (int32_t cols = 4; cols <= 30; cols++)
            for (int32_t rows = 4; rows <= 30; rows++) {
                char spec[64];
                snprintf(spec, sizeof spec, "dots:%dx%d:10:d4:coded", cols, rows);
                dc_target t;
                if (dc_target_parse(spec, strlen(spec), &t, NULL, 0) != 0)
                    continue;
                size_t need = dc_detect_arena_bytes(sizes[k][0], sizes[k][1], &t);
                if (need == 0 || need > limit)
                    fail_msg("%s at %dx%d needs %zu bytes, over %zu", spec, sizes[k][0], sizes[k][1], need, limit);
            }
    }
}

/* A coded board drawn with its big dots (1.5x) where coded.h says, dots
 * 0.4 pitch across (the other sizes as draw_board). */
static void draw_coded_board(int32_t w, int32_t h, const dc_target *t)
{
    for (int32_t r = 0; r < t->rows; r++)
        for (int32_t c = 0; c < t->cols; c++)
            draw_disk(w, h, dot_x8(c), dot_y8(r), dc_coded_bit(t->cols, t->rows, r, c) ? 106 : 70);
}

/* The camera sets its detector up once per SET_TARGET: the coded board's
 * table is built then and lives in the detector, which frames only read,
 * and they report what dc_detect (which builds the table per frame) does. A detector of an invalid target, or holding the
 * table of another board, detects nothing. */
static void test_a_detector_set_up_once_places_a_coded_board(void **state)
{
    (void)state;
    dc_target t = dc_test_target("dots:12x8:10:d4:coded");
    clear_frame(W, H);
    draw_coded_board(W, H, &t);
    static dc_detector det;
    assert_int_equal(dc_detector_init(&det, &t), 0);
    dc_image img;
    assert_int_equal(dc_image_init(&img, W, H, W, frame), 0);
    dc_arena arena;
    dc_arena_init(&arena, arena_buf, need(W, H, &t));
    dc_dot once[96], each[96];
    dc_detect_result res, res_each;
    for (int k = 0; k < 2; k++) { /* the detector is read, never changed, by a frame */
        assert_int_equal(dc_detector_run(&det, &img, NULL, &arena, once, 96, &res), 0);
        assert_int_equal(res.status, DC_DETECT_FOUND);
        assert_int_equal(res.dot_count, 96);
        assert_int_equal(arena.used, 0);
    }
    for (uint32_t i = 0; i < 96; i++) { /* a coded board's indices are its own: no symmetry */
        assert_int_equal(once[i].row, (int)(i / 12));
        assert_int_equal(once[i].col, (int)(i % 12));
    }
    assert_int_equal(dc_detect(&img, &t, NULL, &arena, each, 96, &res_each), 0);
    assert_int_equal(res_each.dot_count, 96);
    assert_memory_equal(once, each, sizeof once);
    /* frames read the detector's table, and build none: with its words
     * blanked no window reads */
    dc_coded_table saved = det.code;
    memset(det.code.entries, 0, sizeof det.code.entries);
    assert_int_equal(dc_detector_run(&det, &img, NULL, &arena, once, 96, &res), -1);
    assert_int_equal(res.reason, DC_REASON_NO_GRID);
    det.code = saved;
    assert_int_equal(dc_detector_run(&det, &img, NULL, &arena, once, 96, &res), 0);

    det.code.rows = 5; /* a 12 x 5 board's table */
    assert_int_equal(dc_detector_run(&det, &img, NULL, &arena, once, 96, &res), -1);
    assert_int_equal(res.reason, DC_REASON_BAD_TARGET);
    dc_target bad = t;
    bad.rows = 1;
    assert_int_equal(dc_detector_init(&det, &bad), -1);
    assert_int_equal(dc_detector_run(&det, &img, NULL, &arena, once, 96, &res), -1);
    assert_int_equal(res.reason, DC_REASON_BAD_TARGET);
    assert_int_equal(dc_detector_init(NULL, &t), -1);
    assert_int_equal(dc_detector_run(NULL, &img, NULL, &arena, once, 96, &res), -1);
    assert_int_equal(res.reason, DC_REASON_BAD_TARGET);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_drawn_board_is_found_at_the_drawn_centres),
    cmocka_unit_test(test_a_detector_set_up_once_places_a_coded_board),
    cmocka_unit_test(test_frame_without_board),
    cmocka_unit_test(test_half_a_board),
    cmocka_unit_test(test_blank_and_saturated_frames),
    cmocka_unit_test(test_small_board_between_the_blank_check_samples),
    cmocka_unit_test(test_one_pixel_frame),
    cmocka_unit_test(test_frame_wider_than_the_arena),
    cmocka_unit_test(test_invalid_arguments),
    cmocka_unit_test(test_coded_boards_fit_the_largest_boards_arena),
    cmocka_unit_test(test_random_frames_get_a_status))
