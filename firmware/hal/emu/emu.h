/* The emulator's HAL implementations (host only; floating point allowed). */
#ifndef DC_EMU_EMU_H
#define DC_EMU_EMU_H

#include <signal.h>
#include <stdint.h>
#include <stdio.h>

#include "firmware/hal/camera.h"
#include "firmware/hal/clock.h"
#include "firmware/hal/emu/motion.h"
#include "firmware/hal/emu/render/board.h"
#include "firmware/hal/emu/render/render.h"
#include "firmware/hal/emu/render/truth.h"
#include "firmware/hal/emu/scenario.h"
#include "firmware/hal/gpio.h"
#include "firmware/hal/link.h"

/* ---- camera: the scenario's board rendered along the operator's motion ---- */
typedef struct {
    const dc_emu_scenario *scenario;
    dc_emu_board board;
    dc_emu_motion motion;
    dc_renderer *renderer;
    uint8_t *pixels;
    uint64_t frames; /* rendered so far; the next frame's index */
    dc_clock clock;
    FILE *truth; /* one JSON line per frame when not NULL */
    dc_dot_truth *truth_dots; /* the last pose's truth, reused while the board is held */
    int truth_count;
    dc_emu_pose truth_pose;
    const char *frames_dir; /* when not NULL, every rendered frame is written there */
} dc_emu_cam;

int dc_emu_cam_create(dc_emu_cam *c, const dc_emu_scenario *s, dc_clock clock, const char *truth_path, char *err,
                      size_t err_cap);
void dc_emu_cam_destroy(dc_emu_cam *c);
/* Writes every frame rendered from now on as DIR/FRAME_ID.pgm (binary PGM,
 * FRAME_ID as in DOTS; each file appears whole, by rename), so tests can
 * compare what the camera sent with the very pixels it saw. Returns 0, or
 * -1 with a message when dir is not a writable folder. */
int dc_emu_cam_save_frames(dc_emu_cam *c, const char *dir, char *err, size_t err_cap);
dc_camera dc_emu_cam_hal(dc_emu_cam *c);

/* ---- link: a pseudo-terminal ------------------------------------------------- */
typedef struct {
    int master;
    int slave_keepalive; /* our own slave fd: keeps the pty alive while no host has it open */
    char slave_name[128];
} dc_emu_pty;

/* Opens a raw pty; with link_path, makes it a symlink to the slave. */
int dc_emu_pty_open(dc_emu_pty *p, const char *link_path, char *err, size_t err_cap);
dc_link dc_emu_pty_hal(dc_emu_pty *p);

/* ---- gpio: scripted lines ------------------------------------------------------ */
/* Trigger edges: SIGUSR1 (one edge each) and the scenario's trigger_hz.
 * Write-protect: the scenario's level, overridden by the control file
 * (when given) holding "write_protect=0" or "write_protect=1". */
typedef struct {
    double trigger_hz;
    uint64_t start_us;
    int write_protect;
    const char *control_path;
    dc_clock clock;
} dc_emu_gpio;

void dc_emu_gpio_init(dc_emu_gpio *g, const dc_emu_scenario *s, const char *control_path, dc_clock clock);
dc_gpio dc_emu_gpio_hal(dc_emu_gpio *g);
void dc_emu_gpio_on_sigusr1(int sig);

#endif
