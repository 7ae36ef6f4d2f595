/* The calibration the app and program tests store and read back: the
 * OPENCV5 model without distortion, pose or table. */
#ifndef DC_TEST_CALIB_FIXTURE_H
#define DC_TEST_CALIB_FIXTURE_H

#include <string.h>

#include "common/calib.h"

/* Focal lengths and principal point in whole pixels. */
static inline dc_calib dc_test_calib(uint32_t sequence, const char *serial, uint16_t w, uint16_t h, int32_t fx,
                                     int32_t fy, int32_t cx, int32_t cy)
{
    dc_calib c;
    memset(&c, 0, sizeof c);
    c.sequence = sequence;
    strcpy(c.serial, serial);
    c.width = w;
    c.height = h;
    c.model = DC_CALIB_MODEL_OPENCV5;
    c.fx = (int64_t)fx << 32;
    c.fy = (int64_t)fy << 32;
    c.cx = (int64_t)cx << 32;
    c.cy = (int64_t)cy << 32;
    return c;
}

#endif
