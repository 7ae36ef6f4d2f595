/* The emulator's scenario: camera, board, rendering, the simulated
 * operator's motion, identity and GPIO, read from a JSON file. Every field
 * is optional (defaults: the seed paper's camera and board) and checked
 * with a message naming it; unknown keys are errors, so typos show. */
#ifndef DC_EMU_SCENARIO_H
#define DC_EMU_SCENARIO_H

#include <stddef.h>
#include <stdint.h>

#include "common/target.h"
#include "firmware/hal/emu/render/camera_model.h"
#include "firmware/hal/emu/render/render.h"

typedef struct {
    dc_emu_camera camera;
    double fps; /* the sensor's top frame rate */
    char sensor[33];
    char target_spec[DC_TARGET_SPEC_MAX + 1];
    dc_target target;
    dc_render_params render;
    uint32_t views;          /* distinct still poses the operator cycles through */
    double distance_mm[2];   /* board centre distance range */
    double tilt_deg;         /* largest board tilt */
    double roll_deg;         /* largest in-plane rotation */
    uint32_t hold_frames;    /* frames the board stays still at each pose */
    uint32_t move_frames;    /* frames of motion between two poses */
    uint32_t corner_views;   /* poses per image corner where the board runs off the image */
    double corner_distance_mm[2]; /* their board centre distance range */
    char serial[33];
    char board[33];
    int write_protect;       /* initial level of the write-protect line */
    double trigger_hz;       /* emulated trigger pulses per second, 0 = none */
} dc_emu_scenario;

/* Fills every field from JSON text (NULL or "" means all defaults).
 * Returns 0, or -1 with a message naming the field. */
int dc_emu_scenario_parse(const char *text, dc_emu_scenario *s, char *err, size_t err_cap);

/* Reads and parses a file. */
int dc_emu_scenario_load(const char *path, dc_emu_scenario *s, char *err, size_t err_cap);

#endif
