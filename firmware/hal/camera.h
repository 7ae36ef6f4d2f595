/* Camera HAL: a source of 8-bit grey frames. Implemented by the emulator
 * (hal/emu: rendered board) and by hal/linux (libcamera, PGM files). */
#ifndef DC_HAL_CAMERA_H
#define DC_HAL_CAMERA_H

#include <stdint.h>

#include "common/image.h"

#define DC_HAL_NAME_MAX 32

typedef struct {
    int32_t width, height;       /* sensor mode, px */
    uint32_t max_rate_mfps;      /* top frame rate of the mode, milli-fps */
    char sensor[DC_HAL_NAME_MAX + 1];
} dc_camera_info;

typedef struct {
    dc_image image;         /* borrowed from the camera, valid until the next capture */
    uint64_t timestamp_us;  /* exposure time on the dc_clock's time base */
    uint32_t sequence;      /* the camera's own frame counter */
} dc_camera_frame;

typedef struct {
    void *ctx;
    void (*get_info)(void *ctx, dc_camera_info *info);
    /* Takes one frame now (blocking for at most one frame time). Returns 0,
     * or -1 when the sensor failed (the app counts it and goes on). */
    int (*capture)(void *ctx, dc_camera_frame *frame);
    /* Optional (NULL: no reason is known): after a capture that returned
     * -1, one line saying why (a request failed, the camera disconnected),
     * for the host's LOG. Valid until the next capture. */
    const char *(*last_error)(void *ctx);
} dc_camera;

#endif
