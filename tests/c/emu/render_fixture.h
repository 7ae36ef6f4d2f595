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

#endif
