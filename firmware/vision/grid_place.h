/* Internal to grid ordering: placing a grown lattice on the board
 * (grid_place.c). A placement maps the board's lattice point b (see grid.h
 * for lattice coordinates) to the lattice cell M b + (ts, tt), M one of
 * DC_GRID_MATRIX_COUNT integer matrices of determinant +1. */
#ifndef DC_VISION_GRID_PLACE_H
#define DC_VISION_GRID_PLACE_H

#include <stdint.h>

#include "common/target.h"
#include "firmware/vision/grid_lattice.h"

/* Matrices: the four rotations after each of 29 unimodular matrices (see
 * grid_place.c), in the order of grid_coded.c. */
#define DC_GRID_MATRIX_ALL 116

/* Matrix m (0 <= m < DC_GRID_MATRIX_ALL) as {a, b, c, d}: (s, t) -> (a s + b t, c s + d t). */
const int8_t *dc_grid_matrix(int32_t m);

typedef struct {
    int32_t m, ts, tt; /* matrix index, translation */
} dc_grid_placement;

/* Lattice node of board dot (row, col) under p, or -1. */
int32_t dc_grid_placed_node(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p,
                            int32_t row, int32_t col);

/* Placements that give every board dot a node and pass the smoothness
 * check; writes up to cap of them and returns how many were written. */
uint32_t dc_grid_find_full_placements(const dc_grid_lattice *lat, const dc_target *tg, dc_grid_placement *out,
                                      uint32_t cap);

/* Placements that put every lattice node on a board dot and pass the
 * smoothness check; writes up to cap, returns how many exist. */
uint32_t dc_grid_find_partial_placements(const dc_grid_lattice *lat, const dc_target *tg, dc_grid_placement *out,
                                         uint32_t cap);

/* Placements that put every lattice node on a board dot, reach every board
 * row and every board column, and pass the smoothness check; writes up to
 * cap, returns how many exist. Reaching every row and column leaves each
 * matrix one translation at most (the lattice cannot slide on the board),
 * so two of them differ by a rotation: the board's own symmetry, or none. */
uint32_t dc_grid_find_covering_placements(const dc_grid_lattice *lat, const dc_target *tg,
                                          dc_grid_placement *out, uint32_t cap);

/* The lattice cell (s, t) of board dot (row, col) under p. */
void dc_grid_placed_cell(const dc_target *tg, const dc_grid_placement *p, int32_t row, int32_t col, int32_t *s,
                         int32_t *t);

/* The board dot (row, col) that lattice cell (s, t) holds under p: 1, or
 * 0 when the cell is off the board. */
int dc_grid_placed_board(const dc_target *tg, const dc_grid_placement *p, int32_t s, int32_t t, int32_t *row,
                         int32_t *col);

/* 1 when every lattice node lands on a board dot under p. */
int dc_grid_placement_inside(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p);

/* 1 when lattice nodes a, b, c (or -1: then 1), which should be equally
 * spaced on a line, are: |a - 2b + c| <= 30 % of |c - a| / 2. */
int dc_grid_triple_smooth(const dc_grid_lattice *lat, int32_t a, int32_t b, int32_t c);

/* 1 when every row and column of the placed board is smooth: three dots
 * that should be equally spaced have |a - 2b + c| <= 30 % of |c - a| / 2
 * (a skipped or doubled dot breaks it). */
int dc_grid_placement_smooth(const dc_grid_lattice *lat, const dc_target *tg, const dc_grid_placement *p);

#endif
