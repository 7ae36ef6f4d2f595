/* The simulated operator: a sequence of still poses that show the whole
 * board (tilts, distances and image regions spread out, as a good
 * calibration needs), visited in turn, each held for hold_frames frames and
 * joined to the next by move_frames frames of smooth motion. The sequence
 * repeats. Deterministic: a function of the scenario and the frame index. */
#ifndef DC_EMU_MOTION_H
#define DC_EMU_MOTION_H

#include <stdint.h>

#include "firmware/hal/emu/render/board.h"
#include "firmware/hal/emu/render/camera_model.h"
#include "firmware/hal/emu/scenario.h"

typedef struct {
    double q[4]; /* rotation board -> camera as a unit quaternion (w, x, y, z) */
    double t[3]; /* mm */
} dc_emu_key_pose;

typedef struct {
    dc_emu_key_pose *keys;
    uint32_t count;
    uint32_t hold_frames, move_frames;
} dc_emu_motion;

/* Builds the key poses; returns 0, or -1 with a message when the board
 * cannot be placed in view. */
int dc_emu_motion_create(dc_emu_motion *m, const dc_emu_scenario *s, const dc_emu_board *board, char *err,
                         size_t err_cap);
void dc_emu_motion_destroy(dc_emu_motion *m);

/* Pose at frame index f; *view gets the key pose's index and *still 1 while
 * the board is held at it. */
void dc_emu_motion_pose(const dc_emu_motion *m, uint64_t f, dc_emu_pose *pose, uint32_t *view, int *still);

#endif
