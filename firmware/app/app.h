/* dotcamd's core: the camera's state machine over the HAL. One call of
 * dc_app_step is one pass of the main loop: take commands from the link,
 * capture and detect when a frame is due, and push queued output without
 * ever waiting for the host. All memory is one block given at start-up. */
#ifndef DC_APP_APP_H
#define DC_APP_APP_H

#include <stddef.h>
#include <stdint.h>

#include "common/arena.h"
#include "common/frame.h"
#include "common/target.h"
#include "common/wire.h"
#include "firmware/app/outbox.h"
#include "firmware/hal/camera.h"
#include "firmware/hal/clock.h"
#include "firmware/hal/gpio.h"
#include "firmware/hal/link.h"
#include "firmware/hal/store.h"
#include "firmware/vision/detect.h"

#define DC_APP_FIRMWARE_VERSION "0.1.0"
#define DC_APP_RATE_WINDOW 16 /* frames the measured rate is averaged over */

typedef struct {
    dc_camera camera;
    dc_link link;
    dc_gpio gpio;
    dc_store store;
    /* Optional (load == NULL: no station key support): a second power-safe
     * store that holds only the station key (firmware/app/station_key.c). */
    dc_store key_store;
    dc_clock clock;
    const char *serial; /* <= 32 bytes UTF-8 */
    const char *board;  /* <= 32 bytes UTF-8 */
} dc_app_config;

typedef enum { DC_APP_IDLE = 0, DC_APP_STREAMING = 1 } dc_app_state;

typedef struct {
    uint32_t frames;         /* frames captured and detected */
    uint32_t dropped;        /* DOTS the host was too slow for, and missed trigger edges */
    uint32_t capture_errors; /* camera failures */
    uint32_t failing;        /* failed captures since the last good one (one LOG per run of them) */
    uint32_t encode_errors;  /* DOTS that could not be encoded */
    uint32_t link_errors;    /* failed link reads or writes */
    uint64_t detect_total_us;
    uint32_t detect_max_us;
    uint32_t rate_mfps; /* last measured rate, kept after the stream stops */
} dc_app_counters;

/* Previews (preview.c, PROTOCOL.md 3.7): one downscaled frame at a time,
 * cut into chunks as the link takes them. */
typedef struct {
    int on;
    uint16_t max_chunk;
    uint16_t scale, width, height; /* fixed by the request */
    uint64_t period_us;            /* 1 / the requested rate */
    uint64_t next_due_us;          /* capture time from which the next frame is previewed */
    uint8_t *pixels;               /* the preview, width x height; from the memory block */
    size_t pixels_cap;
    uint32_t *sums;                /* one sum of f rows per sensor column */
    int sending;                   /* pixels[queued..] still to be cut into chunks */
    uint32_t frame_id;
    uint32_t queued;
    uint32_t dropped_in_row;
    int warned; /* the slow-link LOG went out for this request */
    /* since the request: for the LOG line when previews are turned off */
    uint32_t made, dropped;
} dc_app_preview;

typedef struct {
    dc_app_config cfg;
    dc_camera_info cam;
    char serial[DC_WIRE_NAME_MAX + 1];
    char board[DC_WIRE_NAME_MAX + 1];
    uint64_t start_us;

    /* command input */
    dc_frame_decoder rx;
    uint16_t tx_seq; /* our own counter for DOTS and LOG */

    /* output: whole frames, replies before DOTS, old DOTS dropped */
    dc_outbox out;
    uint8_t *payload; /* scratch for one payload before framing */
    size_t payload_cap;

    /* target and stream */
    int has_target;
    dc_detector detector; /* SET_TARGET's board, with its coded table built there, once */
    dc_app_state state;
    uint8_t mode, flags;
    uint64_t period_us;   /* free-run: time between frames */
    uint64_t next_due_us; /* free-run: when the next frame is due */
    uint32_t trigger_seen;
    uint32_t captures_pending; /* single mode: CAPTURE requests not served */

    /* detector */
    dc_arena arena;
    dc_dot *dots;
    dc_wire_dot *wire_dots;

    /* calibration: the validated record from the store */
    uint8_t *calib;
    size_t calib_len;
    uint8_t calib_slot;
    uint8_t *calib_scratch; /* read-back */
    dc_calib measure_calib;  /* decoded record while measuring; table borrowed from calib */

    /* station key (HMAC-SHA-256); never sent anywhere, see PROTOCOL.md */
    uint8_t station_key[DC_WIRE_KEY_MAX];
    uint8_t station_key_len; /* 0: none provisioned, writes need no tag */

    dc_app_preview preview;

    /* statistics */
    dc_app_counters n;
    uint64_t rate_times[DC_APP_RATE_WINDOW];
    uint32_t rate_count;
} dc_app;

/* Bytes of the memory block dc_app_init needs for this sensor. */
size_t dc_app_memory_bytes(int32_t width, int32_t height);

/* Sets the app up over the HAL in cfg, carving all its buffers out of mem,
 * and loads the stored calibration. Returns 0, or -1 with a message. */
int dc_app_init(dc_app *app, const dc_app_config *cfg, void *mem, size_t mem_bytes, char *err, size_t err_cap);

/* One pass of the main loop; sleeps at most until the next frame is due. */
void dc_app_step(dc_app *app);

/* The counters a STATS answer carries. */
void dc_app_fill_stats(const dc_app *app, dc_msg_stats *s);

/* Handles one received frame (exposed for tests). */
void dc_app_handle_frame(dc_app *app, const dc_frame *f);

#endif
