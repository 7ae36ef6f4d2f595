/* Internal to grid ordering: candidate neighbourhoods, seeds and lattice
 * growth (grid_lattice.c). grid.c places the grown lattice on the board. */
#ifndef DC_VISION_GRID_LATTICE_H
#define DC_VISION_GRID_LATTICE_H

#include <stddef.h>
#include <stdint.h>

#include "common/arena.h"
#include "firmware/vision/blobs.h"

/* One lattice node: a candidate at integer lattice coordinates (s, t), with
 * the image step vectors (Q16.16 px) towards +s and +t measured around it. */
typedef struct {
    int32_t blob;
    int16_t s, t;
    dc_q16 es_u, es_v, et_u, et_v;
} dc_grid_node;

typedef struct {
    const dc_blob *blobs;
    uint32_t count;
    int32_t *order;      /* blob indices by increasing u */
    int32_t *stamp;      /* per blob: id of the last lattice holding it, 0 none */
    int32_t *cells;      /* side * side cells, (s, t) in [-half, half]: node index or -1 */
    dc_grid_node *nodes; /* the current lattice, in breadth-first order */
    int32_t half, side;
    uint32_t node_count;
    uint32_t max_nodes; /* growth stops here: bounds the work on dense clutter (init: count) */
    int32_t lattice_id;
    int32_t smin, smax, tmin, tmax; /* bounding box of the current lattice */
} dc_grid_lattice;

/* Arena bytes for count candidates and lattice coordinates within +-half. */
size_t dc_grid_lattice_bytes(uint32_t count, int32_t half);

/* Allocates the scratch and sorts the candidates. Returns 0 or -1 (arena). */
int dc_grid_lattice_init(dc_grid_lattice *lat, const dc_blob *blobs, uint32_t count, int32_t half,
                         dc_arena *arena);

/* 1 when blob's four nearest size-compatible neighbours form two opposite
 * pairs; basis then receives e_s and e_t (u, v, u, v), right-handed. */
int dc_grid_seed_basis(const dc_grid_lattice *lat, int32_t blob, dc_q16 basis[4]);

/* Grows a new lattice from seed (cleared first); returns its node count. */
uint32_t dc_grid_lattice_grow(dc_grid_lattice *lat, int32_t seed, const dc_q16 basis[4]);

/* Fills the empty cell (s, t) of the current lattice with the candidate
 * nearest to where two nodes in a line with it put it, within growth's
 * tolerance: for the cells of a placed board that growth did not reach.
 * The lines are the board's axes and diagonals, m d for the unit steps d of
 * the board's lattice (m: the placement's matrix, grid_place.h; a lattice
 * grown on a sheared basis has the board's diagonal as an axis). Returns 1
 * when it filled the cell. */
int dc_grid_lattice_fill(dc_grid_lattice *lat, int32_t s, int32_t t, const int8_t m[4]);

/* Node index at (s, t), or -1 when empty or outside the window. */
static inline int32_t dc_grid_cell(const dc_grid_lattice *lat, int32_t s, int32_t t)
{
    if (s < -lat->half || s > lat->half || t < -lat->half || t > lat->half)
        return -1;
    return lat->cells[(s + lat->half) * lat->side + (t + lat->half)];
}

/* Dot size used for compatibility tests: major + minor, Q16.16 px. */
static inline int64_t dc_grid_blob_size(const dc_blob *b) { return (int64_t)b->major + b->minor; }

#endif
