/* Internal to grid ordering: locating a grown lattice on a coded board
 * (grid_coded.c, one function a step; the code is common/coded.h).
 *
 * 1. classify_nodes: each node is classified big or small against its own
 *    lattice neighbours: the ratio of its ellipse's area to the area of its
 *    lattice cell (the cross product of the image steps to its neighbours)
 *    does not change under a local affine map, so tilt, perspective and
 *    distortion, which are locally affine, leave it alone. For a small dot
 *    the ratio is pi/4 (DIAMETER/PITCH)^2, for a big one 2.25 times that; q
 *    is it over the small dot's value. q <= 1.3 is small, q >= 1.75 big, in
 *    between (and a node without two neighbours in different directions)
 *    unread.
 * 2. read_windows: every complete DC_CODED_WINDOW-square block of read nodes
 *    is a window word, looked up under the four rotations in the board's
 *    table (built once per target, dc_detector_init); a match gives a
 *    placement (rotation and translation of the board on the lattice).
 * 3. choose_placement: the placement is the one most windows vote for,
 *    provided no window of that reading matched elsewhere (nor another
 *    reading rivals it, see grid_coded.c). drop_misplaced: a node it puts off
 *    the board is misplaced and dropped.
 * 4. drop_misplaced: rows and columns must be smooth (a skipped dot, the
 *    off-by-one a lattice can make across a gap, is a second difference of a
 *    whole step): all three nodes of a rough triple are dropped; with those
 *    off the board, up to one node in 8; more than that, no placement.
 *    check_code: at most one read node in 20 (and at least one) may then
 *    disagree with the code.
 * 5. cover_windows, grow_covered: only nodes that a window covers which
 *    reads the code under the placement with at most one dot unread or
 *    misread (and no dropped node), or that continue both their row and
 *    their column smoothly from two such nodes (repeatedly), are reported.
 *    report: a dot seen too edge-on for its centre to be measured (axes
 *    below 2:5 and the radius of curvature at the ends of its major axis
 *    under 1.5 px) is not reported; at least two windows must agree, and the reported dots number
 *    at least 20 and span at least 4 pitches along the board's rows and its
 *    columns; unless they are the whole board, which the windows only orient
 *    (two must agree, or the one window of a 4 x 4 board).
 * Anything else is no placement: a wrong index is far worse than no view. */
#ifndef DC_VISION_GRID_CODED_H
#define DC_VISION_GRID_CODED_H

#include <stddef.h>
#include <stdint.h>

#include "common/arena.h"
#include "common/coded.h"
#include "common/target.h"
#include "firmware/vision/grid_lattice.h"
#include "firmware/vision/grid_place.h"

#define DC_GRID_CODED_MIN_DOTS 20
#define DC_GRID_CODED_MIN_SPAN 4

typedef enum {
    DC_GRID_CODED_OK = 0,
    DC_GRID_CODED_TOO_FEW = 1,       /* fewer than two matching windows, or too few / too narrow dots */
    DC_GRID_CODED_CONTRADICTED = 2,  /* windows disagree, or the placed lattice disagrees with the code */
    DC_GRID_CODED_E_ARENA = 3,
} dc_grid_coded_status;

typedef struct {
    uint32_t classified;  /* nodes read big or small */
    uint32_t windows;     /* complete windows read */
    uint32_t matched;     /* of them, found in the code */
    uint32_t agreeing;    /* of them, on the chosen placement */
    uint32_t mismatched;  /* read nodes whose size disagrees with the code under it */
    uint32_t dropped;     /* nodes dropped for rough rows or columns, or not covered */
    uint32_t reported;    /* nodes to report */
    uint32_t thin;        /* covered nodes too edge-on to report (grid_coded.c) */
    uint32_t misread;     /* of the nodes to report, read as the other size than the code has */
    uint32_t shear;       /* the shear (grid_place.h) of the best reading; 0 none */
    int8_t axes[4];       /* the lattice steps of the board's axes under it: board axis 1 is
                           * axes[0] e_s + axes[2] e_t, axis 2 axes[1] e_s + axes[3] e_t */
} dc_grid_coded_info;

/* Arena bytes dc_grid_coded_place needs for count candidates. */
size_t dc_grid_coded_bytes(uint32_t count);

/* Places the current lattice of lat on the coded board tg, whose window
 * words code holds (dc_coded_table_build of tg's cols x rows: it depends on
 * the target alone, so the detector builds it once, dc_detector_init).
 * keep (NULL, or lat->node_count bytes) receives 1 for each node to report,
 * 0 otherwise. */
dc_grid_coded_status dc_grid_coded_place(const dc_grid_lattice *lat, const dc_target *tg, const dc_coded_table *code,
                                         dc_arena *arena, dc_grid_placement *out, uint8_t *keep,
                                         dc_grid_coded_info *info);

#endif
