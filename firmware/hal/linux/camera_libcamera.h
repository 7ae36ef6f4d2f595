/* The libcamera camera behind hal/camera.h: grey frames are the Y plane of
 * YUV420/NV12 buffers. libcamera's thread only hands completed requests to a
 * bounded queue; capture() takes the newest from it in the app's thread. */
#ifndef DC_LINUX_CAMERA_LIBCAMERA_H
#define DC_LINUX_CAMERA_LIBCAMERA_H

#include <stddef.h>
#include <stdint.h>

#include "firmware/hal/camera.h"
#include "firmware/hal/clock.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    const char *camera_id; /* NULL or "": the first camera; else a part of its id */
    int32_t width, height;
    uint32_t fps_milli;
    uint32_t exposure_us; /* 0: automatic */
    uint32_t gain_milli;  /* 0: automatic */
} dc_libcamera_config;

typedef struct dc_libcamera dc_libcamera;

/* NULL with a message naming the camera and what to check. */
dc_libcamera *dc_libcamera_open(const dc_libcamera_config *cfg, dc_clock clock, char *err, size_t err_cap);
void dc_libcamera_close(dc_libcamera *cam);
dc_camera dc_libcamera_hal(dc_libcamera *cam);

#ifdef __cplusplus
}
#endif

#endif
