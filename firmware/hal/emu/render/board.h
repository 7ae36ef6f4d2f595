/* The physical board the renderer draws, derived from a target spec.
 *
 * Board frame: origin at the centre of dot (row 0, col 0), X along a row, Y
 * down the rows, Z = 0 plane, millimetres. Dots are discs of the spec's
 * diameter (pitch / 2 when the spec gives none). On a `marker` board dot
 * (0, 0) is enlarged to 1.6x the diameter, but to at most 0.9x the pitch so
 * it never touches its neighbours. On a `coded` board the big dots that
 * common/coded.h places (computed from the spec here, independently of any
 * detector) are 1.5x the diameter. The board is a rectangle reaching one
 * pitch beyond the outermost dot centres (dots keep at least half a pitch of
 * board around them).
 */
#ifndef DC_EMU_BOARD_H
#define DC_EMU_BOARD_H

#include "common/coded.h"
#include "common/target.h"

typedef struct {
    dc_target target;
    double pitch_mm;
    double radius_mm;        /* ordinary dots */
    double marker_radius_mm; /* dot (0, 0); equals radius_mm without a marker */
    double big_radius_mm;    /* a coded board's big dots; equals radius_mm otherwise */
    double max_radius_mm;    /* the largest dot on the board */
    double x_min, x_max, y_min, y_max; /* board rectangle, mm */
} dc_emu_board;

/* Fills *board from a validated target. Returns 0, or -1 when the target
 * fails dc_target_validate or its dots would overlap. */
int dc_emu_board_init(dc_emu_board *board, const dc_target *target);

/* Centre (mm) of dot (row, col). */
void dc_emu_board_dot_centre(const dc_emu_board *board, int32_t row, int32_t col, double *x_mm, double *y_mm);

static inline double dc_emu_board_dot_radius(const dc_emu_board *board, int32_t row, int32_t col)
{
    if (board->target.coded)
        return dc_coded_bit(board->target.cols, board->target.rows, row, col) ? board->big_radius_mm
                                                                              : board->radius_mm;
    return (row == 0 && col == 0) ? board->marker_radius_mm : board->radius_mm;
}

/* Range of dot rows (inclusive) whose discs may reach the band
 * [y_lo, y_hi]; returns 0 when there is none. */
int dc_emu_board_row_range(const dc_emu_board *board, double y_lo, double y_hi, int32_t *r0, int32_t *r1);

/* Range of columns (inclusive) in one row whose discs may reach [x_lo, x_hi]. */
int dc_emu_board_col_range(const dc_emu_board *board, int32_t row, double x_lo, double x_hi, int32_t *c0, int32_t *c1);

#endif
