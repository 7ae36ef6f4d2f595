/* Measure mode: a detected dot's centre and radius in millimetres on the
 * work plane, from the stored calibration's undistortion table and plane
 * pose, in integer arithmetic only.
 *
 * A pixel is undistorted through the table (dc_calib_undistort), turned
 * into a ray with fx fy cx cy skew, and the ray is cut with the plane
 * R (X, Y, 0) + t. A dot's centre is not the image of the ellipse's centre
 * (perspective shifts it): the ends of the ellipse's two axes are points of
 * the dot's rim, so they are mapped to the plane and the centre is the
 * circle through them (crossing of the two chords' perpendicular
 * bisectors); the radius is their mean distance from it.
 *
 * Working formats: normalised ray Q30 (int64), lengths on the plane and
 * depths Q16 mm (int64), so nothing overflows for planes within 8 m and
 * images up to 8192 px. */
#ifndef DC_APP_MEASURE_H
#define DC_APP_MEASURE_H

#include <stdint.h>

#include "common/calib.h"
#include "firmware/vision/blobs.h"

/* Whether c carries what measure mode needs (plane pose and table). */
int dc_measure_ready(const dc_calib *c);

/* Pixel (Q16.16, distorted, as detected) -> plane point (Q16.16 mm).
 * Returns 0, or -1 when the ray misses the plane (parallel or behind). */
int dc_measure_point(const dc_calib *c, dc_q16 u, dc_q16 v, int64_t *x_mm_q16, int64_t *y_mm_q16);

/* A dot's centre and radius on the plane. Returns 0 or -1. */
int dc_measure_dot(const dc_calib *c, const dc_blob *e, dc_q16 *x_mm, dc_q16 *y_mm, dc_q16 *radius_mm);

#endif
