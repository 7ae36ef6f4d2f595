#include "firmware/hal/emu/render/truth.h"

#include <math.h>

#include "firmware/hal/emu/render/ellipse_fit.h"

#define DC_TWO_PI 6.28318530717958647692

int dc_truth_dot(const dc_emu_camera *cam, const dc_emu_board *board, const dc_emu_pose *pose, int32_t row, int32_t col,
                 dc_dot_truth *out)
{
    if (row < 0 || col < 0 || row >= board->target.rows || col >= board->target.cols)
        return -1;
    dc_dot_truth t;
    t.row = row;
    t.col = col;
    dc_emu_board_dot_centre(board, row, col, &t.x_mm, &t.y_mm);
    t.radius_mm = dc_emu_board_dot_radius(board, row, col);
    t.u_centre = t.v_centre = NAN;
    t.u_contour = t.v_contour = t.major = t.minor = t.angle_deg = NAN;
    t.visible = 0;
    if (dc_emu_camera_project_board(cam, pose, t.x_mm, t.y_mm, &t.u_centre, &t.v_centre) != 0)
        t.u_centre = t.v_centre = NAN;

    double u[DC_TRUTH_CONTOUR_POINTS], v[DC_TRUTH_CONTOUR_POINTS];
    int in_front = 1, inside = 1;
    double lo = -0.5 + DC_TRUTH_MARGIN_PX;
    double hi_u = cam->width - 0.5 - DC_TRUTH_MARGIN_PX, hi_v = cam->height - 0.5 - DC_TRUTH_MARGIN_PX;
    for (int i = 0; i < DC_TRUTH_CONTOUR_POINTS && in_front; i++) {
        double a = DC_TWO_PI * i / DC_TRUTH_CONTOUR_POINTS;
        double x = t.x_mm + t.radius_mm * cos(a), y = t.y_mm + t.radius_mm * sin(a);
        if (dc_emu_camera_project_board(cam, pose, x, y, &u[i], &v[i]) != 0)
            in_front = 0;
        else if (!(u[i] >= lo && u[i] <= hi_u && v[i] >= lo && v[i] <= hi_v))
            inside = 0;
    }
    dc_emu_ellipse e;
    if (in_front && dc_emu_ellipse_fit(u, v, DC_TRUTH_CONTOUR_POINTS, &e) == 0) {
        t.u_contour = e.cu;
        t.v_contour = e.cv;
        t.major = e.major;
        t.minor = e.minor;
        t.angle_deg = e.angle_deg;
        t.visible = inside;
    }
    *out = t;
    return 0;
}

int dc_truth_board(const dc_emu_camera *cam, const dc_emu_board *board, const dc_emu_pose *pose, dc_dot_truth *out,
                   size_t cap)
{
    size_t n = (size_t)board->target.rows * board->target.cols;
    if (n > cap)
        return -1;
    size_t k = 0;
    for (int32_t r = 0; r < board->target.rows; r++)
        for (int32_t c = 0; c < board->target.cols; c++)
            dc_truth_dot(cam, board, pose, r, c, &out[k++]);
    return (int)n;
}
