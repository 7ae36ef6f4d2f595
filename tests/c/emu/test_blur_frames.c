/* The blur across frames and at the image border: the correction image is
 * consumed and cleared by every frame whatever the next one's blur,
 * supersampling, texture or pose (a frame is a function of its parameters
 * only), and a board edge crossing the image border is rendered at the
 * border as it is inside (the border's replicated pixels carry their
 * cells' corrections too). */
#include "tests/c/test_util.h"

#include "tests/c/emu/render_fixture.h"

#include <math.h>
#include <string.h>

#include "firmware/hal/emu/render/render_internal.h"

static int corr_is_clear(const dc_renderer *r)
{
    size_t px = (size_t)r->cam.width * (size_t)r->cam.height;
    for (size_t n = 0; n < px; n++)
        if (r->corr[n] != 0.0f)
            return 0;
    return 1;
}

typedef struct {
    double rv[3], tv[3];
    int32_t ss, light_dots;
    double blur, texture, light;
} frame_spec;

static void params_of(const frame_spec *f, dc_render_params *p)
{
    dc_render_params_default(p);
    p->supersample = f->ss;
    p->light_dots = f->light_dots;
    p->blur_sigma = f->blur;
    p->texture = f->texture;
    p->light = f->light;
    p->noise_sigma = 2.0;
    p->seed = 7;
}

/* Render A, then frames that differ in every way (blur radius beyond a
 * tile, tiny blur, none, one sample, 32 samples, texture, light dots, a
 * board cut by the image border, a board behind the camera, a failing
 * call), then A again: the same floats and bytes as the first time, and
 * no correction left over after any frame. */
static void test_frame_depends_on_its_parameters_only(void **state)
{
    (void)state;
    char err[160];
    static const dc_emu_camera cam = {320, 240, 300.0, 301.0, 161.3, 118.7, 0.0, {-0.2, 0.05, 0.001, -0.001, 0.0}, 5};
    dc_renderer *r = emu_test_renderer(&cam);
    dc_emu_board bd;
    emu_test_board("dots:6x5:20:d9", &bd);
    size_t px = (size_t)cam.width * cam.height;
    float *f0 = malloc(sizeof(float) * px), *f1 = malloc(sizeof(float) * px);
    uint8_t *u0 = malloc(px), *u1 = malloc(px);
    assert_true(f0 != NULL && f1 != NULL && u0 != NULL && u1 != NULL);
    static const frame_spec A = {{0.3, -0.25, 0.1}, {-50.0, -40.0, 260.0}, 8, 0, 0.8, 0.0, 0.3};
    static const frame_spec others[] = {
        {{-0.2, 0.3, 0.4}, {-90.0, -30.0, 200.0}, 3, 1, 5.0, 20.0, 0.5},  /* radius 21 > tile, cut by the border */
        {{0.1, 0.1, 0.0}, {-40.0, -35.0, 240.0}, 32, 0, 0.05, 0.0, 0.0}, /* tiny blur, 32 samples */
        {{0.3, -0.25, 0.1}, {-50.0, -40.0, 260.0}, 8, 0, 0.0, 0.0, 0.3},  /* A without blur */
        {{0.0, 0.6, 0.0}, {-45.0, -40.0, 150.0}, 1, 0, 2.0, 8.0, 0.2},   /* one sample per pixel */
        {{0.0, 0.0, 0.0}, {-50.0, -40.0, -260.0}, 8, 0, 0.8, 0.0, 0.3},  /* board behind the camera */
        {{0.2, 0.2, 0.2}, {-300.0, -40.0, 100.0}, 16, 1, 1.3, 5.0, 0.0}, /* mostly outside the image */
        {{0.3, -0.25, 0.1}, {-50.0, -40.0, 260.0}, 8, 0, 16.0, 0.0, 0.3}, /* the widest blur */
    };
    dc_render_params p;
    dc_emu_pose pose;
    params_of(&A, &p);
    dc_emu_pose_from_rvec(A.rv, A.tv, &pose);
    assert_int_equal(dc_render_board_float(r, &bd, &pose, &p, f0, err, sizeof err), 0);
    assert_true(corr_is_clear(r));
    assert_true(dc_renderer_supersampled(r) > 100);
    assert_int_equal(dc_render_board(r, &bd, &pose, &p, u0, cam.width, err, sizeof err), 0);
    assert_true(corr_is_clear(r));
    for (size_t k = 0; k < sizeof others / sizeof others[0]; k++) {
        dc_render_params q;
        dc_emu_pose pq;
        params_of(&others[k], &q);
        dc_emu_pose_from_rvec(others[k].rv, others[k].tv, &pq);
        assert_int_equal(dc_render_board(r, &bd, &pq, &q, u1, cam.width, err, sizeof err), 0);
        assert_true(corr_is_clear(r));
        /* A failing call (invalid parameters) between frames. */
        q.supersample = 0;
        assert_int_equal(dc_render_board(r, &bd, &pq, &q, u1, cam.width, err, sizeof err), -1);
        assert_true(corr_is_clear(r));
        /* Then A again, float and bytes. */
        assert_int_equal(dc_render_board_float(r, &bd, &pose, &p, f1, err, sizeof err), 0);
        assert_memory_equal(f0, f1, sizeof(float) * px);
        assert_int_equal(dc_render_board(r, &bd, &pose, &p, u1, cam.width, err, sizeof err), 0);
        assert_memory_equal(u0, u1, px);
        assert_true(corr_is_clear(r));
    }
    free(f0);
    free(f1);
    free(u0);
    free(u1);
    dc_renderer_destroy(r);
}

/* A fronto-parallel distortion-free view is invariant along a board edge,
 * so where the board's bottom edge runs out of the image at the left (and
 * right) border, the border columns must equal the columns well inside. The
 * blur repeats the border pixel beyond the image; those copies carry that
 * pixel's cell corrections too, or the border columns lose part of the
 * sub-pixel correction (grey levels of error at blur 0.5). Also a corner:
 * the board's bottom-right corner region cut by both borders would need a 2D
 * scene, so only edges are compared. */
static void test_edge_across_the_border_matches_the_inside(void **state)
{
    (void)state;
    char err[160];
    static const dc_emu_camera flat = {300, 500, 1000.0, 1000.0, 149.5, 249.5, 0.0, {0.0}, 0};
    dc_renderer *r = emu_test_renderer(&flat);
    dc_emu_board bd;
    emu_test_board("dots:2x2:40:d10", &bd);
    uint8_t *img = malloc((size_t)flat.width * flat.height);
    assert_non_null(img);
    const double sigmas[] = {0.5, 0.8, 2.0};
    const int32_t sss[] = {2, 5, 8};
    for (size_t si = 0; si < 3; si++)
        for (size_t qi = 0; qi < 3; qi++) {
            double worst = 0.0, worst_v = 0.0;
            for (int n = 0; n < 4; n++) {
                /* Board x in [-40, 80] mm -> u in [-100.5, 139.5] (2 px per
                 * mm): the bottom edge at v = 249.5 + phase crosses the left
                 * border... */
                double rv[3] = {0.0, 0.0, 0.0}, tv[3] = {-85.0, -80.0 + n * 0.137, 500.0};
                dc_emu_pose pose;
                dc_emu_pose_from_rvec(rv, tv, &pose);
                dc_render_params p = emu_test_step_params(sigmas[si]);
                p.supersample = sss[qi];
                assert_int_equal(dc_render_board(r, &bd, &pose, &p, img, flat.width, err, sizeof err), 0);
                const float *sc = dc_renderer_scene(r);
                double edge = flat.cy + flat.fy * (bd.y_max + tv[1]) / tv[2];
                for (int32_t j = (int32_t)edge - 12; j <= (int32_t)edge + 12; j++) {
                    double inside = sc[(size_t)j * flat.width + 60];
                    for (int32_t i = 0; i < 12; i++)
                        worst = fmax(worst, fabs(sc[(size_t)j * flat.width + i] - inside));
                }
                /* The same edge across the right border (board u in [89.5,
                 * 329.5], dots at u 169.5 and 249.5 above row 180). */
                tv[0] = 10.0;
                dc_emu_pose_from_rvec(rv, tv, &pose);
                assert_int_equal(dc_render_board(r, &bd, &pose, &p, img, flat.width, err, sizeof err), 0);
                for (int32_t j = (int32_t)edge - 12; j <= (int32_t)edge + 12; j++) {
                    double inside = sc[(size_t)j * flat.width + 200];
                    for (int32_t i = flat.width - 12; i < flat.width; i++)
                        worst = fmax(worst, fabs(sc[(size_t)j * flat.width + i] - inside));
                }
                /* ...and a vertical edge, the board's right one at u = 229.5
                 * + phase, running out of the image at the top (board y in
                 * [-130.5, 109.5] px, the dots above row 40). */
                tv[0] = -40.0 + n * 0.137;
                tv[1] = -150.0;
                dc_emu_pose_from_rvec(rv, tv, &pose);
                assert_int_equal(dc_render_board(r, &bd, &pose, &p, img, flat.width, err, sizeof err), 0);
                sc = dc_renderer_scene(r);
                edge = flat.cx + flat.fx * (bd.x_max + tv[0]) / tv[2];
                for (int32_t i = (int32_t)edge - 12; i <= (int32_t)edge + 12; i++) {
                    double inside = sc[(size_t)60 * flat.width + i];
                    for (int32_t j = 0; j < 12; j++)
                        worst_v = fmax(worst_v, fabs(sc[(size_t)j * flat.width + i] - inside));
                }
                /* Across the bottom (board v in [289.5, 529.5], dots above
                 * row 460 and left of column 160). */
                tv[1] = 60.0;
                dc_emu_pose_from_rvec(rv, tv, &pose);
                assert_int_equal(dc_render_board(r, &bd, &pose, &p, img, flat.width, err, sizeof err), 0);
                for (int32_t i = (int32_t)edge - 12; i <= (int32_t)edge + 12; i++) {
                    double inside = sc[(size_t)400 * flat.width + i];
                    for (int32_t j = flat.height - 12; j < flat.height; j++)
                        worst_v = fmax(worst_v, fabs(sc[(size_t)j * flat.width + i] - inside));
                }
            }
            printf("blur %.1f, ss %d: edge across the left/right border, border columns vs inside worst %.5f grey; "
                   "across the top/bottom %.5f\n",
                   sigmas[si], sss[qi], worst, worst_v);
            assert_true(worst < 1e-3);
            assert_true(worst_v < 1e-3);
        }
    free(img);
    dc_renderer_destroy(r);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_frame_depends_on_its_parameters_only),
    cmocka_unit_test(test_edge_across_the_border_matches_the_inside))
