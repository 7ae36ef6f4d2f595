/* Set-up shared by the renderer's cmocka tests: a renderer and a board,
 * failing the test on bad input. */
#ifndef DC_TEST_RENDER_FIXTURE_H
#define DC_TEST_RENDER_FIXTURE_H

#include "tests/c/test_util.h"

#include "common/target.h"
#include "firmware/hal/emu/render/board.h"
#include "firmware/hal/emu/render/render.h"

static inline dc_renderer *emu_test_renderer(const dc_emu_camera *cam)
{
    char err[160];
    dc_renderer *r = dc_renderer_create(cam, err, sizeof err);
    assert_non_null(r);
    return r;
}

static inline void emu_test_board(const char *spec, dc_emu_board *board)
{
    char err[160];
    dc_target t;
    assert_int_equal(dc_target_parse(spec, strlen(spec), &t, err, sizeof err), 0);
    assert_int_equal(dc_emu_board_init(board, &t), 0);
}

/* Parameters for an image that a closed-form expectation can be written
 * for: no noise, even light and the given blur (0: none). */
static inline dc_render_params emu_test_clean_params(double blur_sigma)
{
    dc_render_params p;
    dc_render_params_default(&p);
    p.noise_sigma = 0.0;
    p.light = 0.0;
    p.blur_sigma = blur_sigma;
    return p;
}

/* The same with black dots on a board of 255 over a black background, so
 * that a board edge is a step from 0 to 255. */
static inline dc_render_params emu_test_step_params(double blur_sigma)
{
    dc_render_params p = emu_test_clean_params(blur_sigma);
    p.dark = 0.0;
    p.bright = 255.0;
    p.background = 0.0;
    return p;
}

#endif
