/* Ground truth of every dot of a rendered board, independent of any detector.
 *
 * For each dot: the projection of its centre, and the "ideal imaged circle
 * contour": DC_TRUTH_CONTOUR_POINTS points of the dot's boundary circle
 * projected through the full camera model (distortion included) and fitted
 * with an ellipse by least squares. Under perspective the contour centre is
 * not the centre's projection; the difference is the bias a calibration must
 * correct. A dot is visible when the whole contour lies in front of the
 * camera and at least DC_TRUTH_MARGIN_PX inside the image border (the image
 * spans [-0.5, width - 0.5] x [-0.5, height - 0.5]).
 */
#ifndef DC_EMU_TRUTH_H
#define DC_EMU_TRUTH_H

#include <stddef.h>
#include <stdint.h>

#include "firmware/hal/emu/render/board.h"
#include "firmware/hal/emu/render/camera_model.h"

#define DC_TRUTH_CONTOUR_POINTS 720
#define DC_TRUTH_MARGIN_PX 2.0

typedef struct {
    int32_t row, col;
    double x_mm, y_mm, radius_mm;  /* the dot on the board */
    double u_centre, v_centre;     /* projected centre, NaN when behind the camera */
    double u_contour, v_contour;   /* fitted contour ellipse, NaN when it cannot be fitted */
    double major, minor;           /* full axes, px */
    double angle_deg;              /* [0, 180) from +u towards +v */
    int32_t visible;
} dc_dot_truth;

/* Truth of one dot. Returns 0 (the dot exists), or -1 for a bad row/col. */
int dc_truth_dot(const dc_emu_camera *cam, const dc_emu_board *board, const dc_emu_pose *pose, int32_t row, int32_t col,
                 dc_dot_truth *out);

/* Truth of every dot, row-major. Returns the dot count, or -1 when cap is too small. */
int dc_truth_board(const dc_emu_camera *cam, const dc_emu_board *board, const dc_emu_pose *pose, dc_dot_truth *out,
                   size_t cap);

#endif
