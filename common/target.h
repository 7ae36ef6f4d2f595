/* Calibration board description and its spec-string parser.
 *
 *   dots:COLSxROWS:PITCH[:dDIAMETER][:marker]   symmetric grid
 *   dots:COLSxROWS:PITCH:dDIAMETER:coded        coded symmetric grid: big dots
 *                                               (1.5x DIAMETER) where coded.h says,
 *                                               so any 4x4 window locates itself
 *   adots:COLSxROWS:PITCH[:dDIAMETER]           asymmetric grid, OpenCV layout:
 *                                               dot (i, j) at ((2j + i%2)*PITCH, i*PITCH)
 * Lengths are millimetres with up to 3 decimals and are stored in micrometres.
 * Dot (row 0, col 0) is the board origin; X runs along a row.
 */
#ifndef DC_COMMON_TARGET_H
#define DC_COMMON_TARGET_H

#include <stddef.h>
#include <stdint.h>

#define DC_TARGET_MAX_SIDE 100
#define DC_TARGET_MAX_DOTS 2048
#define DC_TARGET_MAX_PITCH_UM 1000000 /* 1 m */
#define DC_TARGET_SPEC_MAX 64          /* longest spec string, without NUL */
#define DC_TARGET_ERR_MAX 96           /* error buffer size that always suffices */

typedef enum { DC_GRID_SYMMETRIC = 0, DC_GRID_ASYMMETRIC = 1 } dc_grid_kind;

typedef struct {
    dc_grid_kind kind;
    uint16_t cols;       /* dots per row */
    uint16_t rows;
    int32_t pitch_um;    /* centre distance (symmetric) or PITCH of the layout above */
    int32_t diameter_um; /* 0 when the spec does not give it */
    uint8_t has_marker;  /* one enlarged dot at row 0, col 0 (symmetric only) */
    uint8_t coded;       /* coded v1 board (symmetric, DIAMETER given, sizes of coded.h) */
} dc_target;

/* Parses spec (len bytes, no NUL needed). Returns 0, or -1 and writes a
 * message naming the bad part into err (when err_cap > 0). */
int dc_target_parse(const char *spec, size_t len, dc_target *out, char *err, size_t err_cap);

/* Checks the invariants the parser guarantees, for targets that arrive in
 * binary form. Returns 0 or -1. */
int dc_target_validate(const dc_target *t);

/* Canonical spec string; returns its length, or -1 if cap is too small. */
int dc_target_format(const dc_target *t, char *buf, size_t cap);

/* Diameter of dot (row, col) in micrometres, rounded: DIAMETER, 1.5x
 * DIAMETER for a coded board's big dots, 0 when the spec gives none. */
int32_t dc_target_dot_diameter_um(const dc_target *t, int32_t row, int32_t col);

/* 1 when dot (row, col) is one of a coded board's big dots. */
int dc_target_dot_is_big(const dc_target *t, int32_t row, int32_t col);

static inline uint32_t dc_target_dot_count(const dc_target *t) { return (uint32_t)t->cols * t->rows; }

/* Board position of dot (row, col) in micrometres. */
void dc_target_object_point(const dc_target *t, int32_t row, int32_t col, int32_t *x_um, int32_t *y_um);

#endif
