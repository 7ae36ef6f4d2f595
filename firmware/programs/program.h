/* The life of a camera program, shared by dotcamd and dotcam-emu: open the
 * back-ends and the two stores, give the app its one memory block, install
 * the signal handlers, announce, run dc_app_step until SIGTERM or SIGINT,
 * then close. A program supplies only its back-ends, through the hooks of a
 * dc_program_def; everything around them happens here, in one order, so the
 * two programs cannot drift apart in how they start, run and stop. What a
 * program opens it hands over with dc_program_on_close, so that one place
 * closes it, whether the program then ran or failed part-way through open.
 *
 * Signals: SIGTERM and SIGINT end the loop after the current step (exit 0);
 * SIGUSR1 goes to the back-end's trigger handler (one edge each); SIGPIPE is
 * ignored, so a vanished host is a link error and not the end of the camera.
 *
 * Messages go to stderr as "NAME: what failed: why"; a program that cannot
 * start exits with DC_PROGRAM_EXIT_START. */
#ifndef DC_PROGRAMS_PROGRAM_H
#define DC_PROGRAMS_PROGRAM_H

#include <stddef.h>

#include "firmware/app/app.h"
#include "firmware/hal/camera.h"
#include "firmware/hal/store_ab.h"

#define DC_PROGRAM_EXIT_OK 0
#define DC_PROGRAM_EXIT_START 2 /* bad options, or a back-end, store or the app did not start */

typedef struct dc_program dc_program;

typedef struct {
    const char *name; /* the program's name, the first word of each of its messages */
    /* Put between "NAME: " and the app's own reason when dc_app_init
     * refuses ("" or e.g. "app: "). */
    const char *app_error_label;
    /* SIGUSR1's handler: the back-end's trigger edge. NULL: left as it is. */
    void (*on_trigger_signal)(int sig);
    void *ctx; /* the program's own state, handed to every hook */
    /* Opens the back-ends, and the stores with dc_program_open_stores at the
     * point of the program's choosing, and fills cfg's camera, link, gpio,
     * clock, serial and board. Each back-end it opens it registers with
     * dc_program_on_close. On failure it has printed what failed and returns
     * -1 (what it registered so far is closed all the same). */
    int (*open)(void *ctx, dc_program *p, dc_app_config *cfg);
    /* The start-up line(s), once the app runs and the signals are in place.
     * May be NULL. */
    void (*announce)(void *ctx, const dc_program *p);
} dc_program_def;

#define DC_PROGRAM_MAX_CLOSERS 8

typedef struct {
    void (*close_fn)(void *obj);
    void *obj;
} dc_program_closer;

struct dc_program {
    const dc_program_def *def;
    dc_store_ab store;     /* the calibration record's A/B store */
    dc_store_ab key_store; /* the station key's own A/B store, STORE/key */
    dc_camera_info camera; /* the mode the camera reported when the app started */
    size_t mem_bytes;      /* the app's one memory block, allocated once for the program's life */
    void *mem;
    dc_app app;
    dc_program_closer closers[DC_PROGRAM_MAX_CLOSERS]; /* registered by open, run last first */
    int closer_count;
};

/* close_fn(obj) is to run once when the program ends: after the loop, after an
 * app that did not start, or after open failed later on. Closers run in the
 * reverse order of registration. More than DC_PROGRAM_MAX_CLOSERS is a
 * program's bug: it is reported and the process aborts. */
void dc_program_on_close(dc_program *p, void (*close_fn)(void *obj), void *obj);

/* Opens the calibration store in dir and the station key's store in dir/key
 * (both created when missing) and puts them into cfg. On failure prints
 * "NAME: store: why" or "NAME: key store: why", each followed by its hint
 * when the hint is not NULL (" (check ...)"), and returns -1. */
int dc_program_open_stores(dc_program *p, dc_app_config *cfg, const char *dir, const char *store_hint,
                           const char *key_store_hint);

/* Runs the program described by def in p (which may be uninitialised) and
 * returns its exit status: DC_PROGRAM_EXIT_OK after SIGTERM or SIGINT,
 * DC_PROGRAM_EXIT_START when it could not start. */
int dc_program_main(dc_program *p, const dc_program_def *def);

#endif
