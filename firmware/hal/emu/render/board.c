#include "firmware/hal/emu/render/board.h"

#include <math.h>

int dc_emu_board_init(dc_emu_board *board, const dc_target *target)
{
    if (dc_target_validate(target) != 0)
        return -1;
    dc_emu_board b;
    b.target = *target;
    b.pitch_mm = target->pitch_um / 1000.0;
    double diameter = target->diameter_um > 0 ? target->diameter_um / 1000.0 : b.pitch_mm / 2.0;
    b.radius_mm = diameter / 2.0;
    b.marker_radius_mm = b.radius_mm;
    if (target->has_marker) {
        double enlarged = fmin(1.6 * diameter, 0.9 * b.pitch_mm);
        b.marker_radius_mm = fmax(enlarged, diameter) / 2.0;
    }
    b.big_radius_mm = target->coded ? b.radius_mm * DC_CODED_BIG_NUM / DC_CODED_BIG_DEN : b.radius_mm;
    b.max_radius_mm = fmax(b.marker_radius_mm, b.big_radius_mm);
    /* Nearest neighbours: pitch (symmetric) or pitch*sqrt(2) (asymmetric). */
    double spacing = target->kind == DC_GRID_ASYMMETRIC ? b.pitch_mm * sqrt(2.0) : b.pitch_mm;
    if (!(2.0 * b.max_radius_mm < spacing))
        return -1;
    double x_last = target->kind == DC_GRID_ASYMMETRIC
                        ? (2.0 * (target->cols - 1) + (target->rows > 1 ? 1.0 : 0.0)) * b.pitch_mm
                        : (target->cols - 1) * b.pitch_mm;
    double y_last = (target->rows - 1) * b.pitch_mm;
    b.x_min = -b.pitch_mm;
    b.y_min = -b.pitch_mm;
    b.x_max = x_last + b.pitch_mm;
    b.y_max = y_last + b.pitch_mm;
    *board = b;
    return 0;
}

void dc_emu_board_dot_centre(const dc_emu_board *board, int32_t row, int32_t col, double *x_mm, double *y_mm)
{
    double p = board->pitch_mm;
    if (board->target.kind == DC_GRID_ASYMMETRIC)
        *x_mm = (2.0 * col + (row % 2)) * p;
    else
        *x_mm = col * p;
    *y_mm = row * p;
}

static int clamp_range(double lo, double hi, int32_t n, int32_t *a, int32_t *b)
{
    if (!(lo <= hi) || hi < 0.0 || lo > n - 1)
        return 0;
    double l = lo < 0.0 ? 0.0 : ceil(lo);
    double h = hi > n - 1 ? n - 1 : floor(hi);
    if (l > h)
        return 0;
    *a = (int32_t)l;
    *b = (int32_t)h;
    return 1;
}

int dc_emu_board_row_range(const dc_emu_board *board, double y_lo, double y_hi, int32_t *r0, int32_t *r1)
{
    double p = board->pitch_mm, r = board->max_radius_mm;
    return clamp_range((y_lo - r) / p, (y_hi + r) / p, board->target.rows, r0, r1);
}

int dc_emu_board_col_range(const dc_emu_board *board, int32_t row, double x_lo, double x_hi, int32_t *c0, int32_t *c1)
{
    double p = board->pitch_mm, r = board->max_radius_mm;
    double lo = (x_lo - r) / p, hi = (x_hi + r) / p;
    if (board->target.kind == DC_GRID_ASYMMETRIC) {
        lo = (lo - (row % 2)) / 2.0;
        hi = (hi - (row % 2)) / 2.0;
    }
    return clamp_range(lo, hi, board->target.cols, c0, c1);
}
