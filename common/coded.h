/* Coded dot boards ("coded v1", common/PROTOCOL.md section 7): which dots
 * of a `dots:COLSxROWS:PITCH:dDIAMETER:coded` board are big, and the 4x4
 * window words a detector reads to locate a partial view.
 *
 * The pattern is a window of one fixed master array of DC_CODED_MASTER_COLS
 * x DC_CODED_MASTER_ROWS bits (1 = big dot), so it is a function of COLS and
 * ROWS alone: a board with COLS >= ROWS takes the master's top-left ROWS x
 * COLS corner, a taller board the transpose of its top-left COLS x ROWS
 * corner. In the master (hence in every board) all 4x4 window words and
 * their four rotations are pairwise at Hamming distance >= 2, and no window
 * is within distance 1 of its own rotations; so a view is located by an
 * exact window match, and one misread dot can make a window unreadable but
 * never make it read as another.
 *
 * The master is a constant table (dc_coded_bit); dc_coded_generate
 * recomputes it from its definition (an integer PRNG and a repair search),
 * which the tests compare with the table. Integer only, no allocation. */
#ifndef DC_COMMON_CODED_H
#define DC_COMMON_CODED_H

#include <stddef.h>
#include <stdint.h>

#define DC_CODED_VERSION 1
#define DC_CODED_MASTER_COLS 30
#define DC_CODED_MASTER_ROWS 20
#define DC_CODED_WINDOW 4 /* windows are 4x4 dots */
#define DC_CODED_MIN_SIDE 4
/* Longest and shortest side of a coded board: the master's. */
#define DC_CODED_MAX_LONG DC_CODED_MASTER_COLS
#define DC_CODED_MAX_SHORT DC_CODED_MASTER_ROWS
/* Windows of the largest board, and their words with all rotations. */
#define DC_CODED_MAX_WINDOWS ((DC_CODED_MASTER_COLS - 3) * (DC_CODED_MASTER_ROWS - 3))
#define DC_CODED_MAX_WORDS (4 * DC_CODED_MAX_WINDOWS)
/* Big dots are DC_CODED_BIG_NUM / DC_CODED_BIG_DEN times DIAMETER. */
#define DC_CODED_BIG_NUM 3
#define DC_CODED_BIG_DEN 2

/* 1 when a coded board of cols x rows exists (both sides >= 4, the longer
 * <= DC_CODED_MAX_LONG, the shorter <= DC_CODED_MAX_SHORT). */
int dc_coded_size_ok(int32_t cols, int32_t rows);

/* 1 when dot (row, col) of the cols x rows coded board is big, else 0
 * (also 0 outside the board or for a size that has no coded board). */
int dc_coded_bit(int32_t cols, int32_t rows, int32_t row, int32_t col);

/* The 4x4 window word with top-left dot (row, col): bit 4 i + j is dot
 * (row + i, col + j), for i, j in 0..3. The window must lie on the board. */
uint16_t dc_coded_window(int32_t cols, int32_t rows, int32_t row, int32_t col);

/* The word rotated by a quarter turn: bit (i, j) of the result is bit
 * (3 - j, i) of w, i.e. the 4x4 array turned clockwise (rows down, columns
 * right). */
uint16_t dc_coded_rotate(uint16_t w);

/* Look-up table of one board: every window word under every rotation,
 * sorted, as (word << 16) | (rotation << 12) | window index, window index =
 * row * (cols - 3) + col of its top-left dot. Words are unique. */
typedef struct {
    int32_t cols, rows;
    uint32_t count;
    uint32_t entries[DC_CODED_MAX_WORDS];
} dc_coded_table;

/* Fills the table for a cols x rows board. Returns 0, or -1 when the size
 * has no coded board. */
int dc_coded_table_build(dc_coded_table *table, int32_t cols, int32_t rows);

/* Finds word w: returns 1 and the window's top-left dot and the rotation r
 * such that w == dc_coded_rotate^r(window), or 0 when no window reads w. */
int dc_coded_table_find(const dc_coded_table *table, uint16_t w, int32_t *row, int32_t *col, int32_t *rotation);

/* Scratch bytes dc_coded_generate needs. */
#define DC_CODED_GENERATE_WORK_BYTES ((size_t)65536 * sizeof(uint16_t))

/* Recomputes the master from the coded v1 definition into bits
 * (DC_CODED_MASTER_ROWS * DC_CODED_MASTER_COLS bytes, row-major, 0 or 1),
 * with work of DC_CODED_GENERATE_WORK_BYTES bytes (2-byte aligned). Returns
 * the number of repair steps it took, or -1 (bad arguments, or no valid
 * array within the step limit, which the definition rules out). */
int32_t dc_coded_generate(uint8_t *bits, void *work, size_t work_bytes);

#endif
