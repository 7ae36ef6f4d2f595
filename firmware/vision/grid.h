/* Grid ordering: finds the board's COLS x ROWS lattice among dot candidates
 * and gives every board position (row, col) its candidate.
 *
 * How: each candidate's four nearest size-compatible neighbours must form two
 * opposite pairs for it to seed a lattice. From a seed the lattice grows
 * breadth-first in integer lattice coordinates (s, t); the next dot is
 * predicted by extrapolating from the two dots behind it (or from the local
 * step vectors), so perspective and lens distortion bend the lattice without
 * breaking it. Candidates are accepted only near the prediction and with a
 * size and contrast compatible with the dot they are reached from, which
 * rejects clutter (text, clips, texture, a second board apart from this one).
 * Once grown, each node is checked against the midpoint of its two
 * neighbours (a better candidate there replaces it; an empty cell there is
 * filled). The lattice is then placed on the board by one of the four proper
 * rotations (each also after a unit shear, for strongly foreshortened
 * views) and a translation; a placement whose rows and columns are not
 * smooth (second differences above 30 % of the step) is refused, so clutter
 * standing in for a dot gives NO_GRID rather than a wrong grid. The seed's
 * basis is made right-handed in the image (cross(e_s, e_t) > 0 with u right
 * and v down) and every placement matrix has determinant +1, so a mirrored
 * ordering cannot come out.
 *
 * Orientation: a `marker` board puts the corner whose dot is clearly larger
 * (area >= 1.6x its two neighbours') at row 0, col 0. An `adots` board with an
 * odd row count is fixed by its staggering. Otherwise (plain symmetric
 * boards, adots with even rows) the board's symmetry is broken by a
 * convention on the image directions of +X (along a row) and +Y (down the
 * rows): a rectangular board takes the one of its two placements whose +X
 * points more along the (+u, +v) diagonal, so an upright board has row 0 at
 * the top and col 0 at the left and a portrait (90-degree) board has +X down
 * the image; a square board takes the one of its four whose +X points most
 * along +u. The ties fall at 45-degree rolls, away from the common poses.
 *
 * Coded boards (`:coded`, common/coded.h) need no convention: each lattice
 * grown is located by the 4x4 windows of big and small dots it shows
 * (grid_coded.h), from any part of the board, at any rotation, even when it
 * grew on a sheared basis. It is FOUND when it covers the board and PARTIAL
 * (with allow_partial) when it holds at least 20 dots spanning 4 pitches
 * both ways with two agreeing windows and none against; windows that
 * disagree, or a placed lattice the code or the smoothness check
 * contradicts beyond a few dropped dots, give AMBIGUOUS; too little gives
 * NO_GRID. A misread dot does not move the view; only dots that windows
 * reading the code confirm (or that continue their rows and columns
 * smoothly from them) are reported, less those seen too edge-on for their
 * centres to be measured (grid_coded.c's thin dots, which still help read
 * the code), so a whole board with such dots is PARTIAL.
 *
 * Plain boards seen with a few dots missing (cut by the frame, under a
 * clip, in glare: up to 3, or an eighth of the board) are PARTIAL with
 * allow_partial when their placement is unambiguous: the lattice must reach
 * every row and every column of the board (an adots board's columns are
 * its 2 COLS positions along X) with every node on a board dot. That
 * leaves each rotation one translation at most, and two rotations that
 * both fit are then the board's own symmetry, which the orientation rule
 * above decides: the marker must be found and clearly larger than its
 * neighbours (than the diagonal one when both are missing), an odd-row
 * adots board cannot be turned at all, the others take the convention.
 * Placements that differ otherwise (two shear classes) are AMBIGUOUS.
 * Before orienting, the board's empty cells take the candidates that sit
 * where two dots in line with them (along an axis or a diagonal) put them,
 * kept only if the rows stay smooth (a board completed so is FOUND). A
 * part of the board that does not reach every row and column (a whole
 * outer row lost) is placed only by a marker (the one placement with the
 * big dot at row 0, col 0); on the other boards it is AMBIGUOUS, since a
 * part can fit one way up to rotation without the board's symmetry
 * explaining the others (an odd-row adots board without its first row is
 * an even-row board, turned onto itself by a half turn).
 *
 * Dots cut by the frame's edge never reach this stage, whole ones do up to
 * within a pixel of it (blobs.h): a board that runs off the frame is
 * PARTIAL at best (with allow_partial; NO_GRID without), and a marker board
 * whose marker is cut cannot be oriented (AMBIGUOUS or NO_GRID).
 *
 * Lattice coordinates: symmetric dot (row, col) sits at (s, t) = (col, row);
 * adots dot (row i, col j), board point (x, y) = (2j + i%2, i) in pitch units,
 * sits at (s, t) = ((x + y) / 2, (y - x) / 2), because its nearest neighbours
 * are the diagonal ones.
 *
 * Integer only; scratch from the caller's arena, all released on return. */
#ifndef DC_VISION_GRID_H
#define DC_VISION_GRID_H

#include <stddef.h>
#include <stdint.h>

#include "common/arena.h"
#include "common/coded.h"
#include "common/target.h"
#include "firmware/vision/blobs.h"

typedef enum {
    DC_GRID_FOUND = 0,     /* every board dot has a candidate */
    DC_GRID_PARTIAL = 1,   /* part of the board, placed unambiguously (see above) */
    DC_GRID_NO_GRID = 2,   /* no lattice of the board's shape */
    DC_GRID_AMBIGUOUS = 3, /* lattice found, orientation or position undecidable */
    DC_GRID_E_ARENA = 4,   /* the arena is too small */
    DC_GRID_E_INPUT = 5,   /* invalid target or arguments */
} dc_grid_status;

typedef struct {
    dc_grid_status status;
    uint32_t matched;         /* board positions that got a candidate */
    uint32_t lattices;        /* lattices grown */
    uint32_t largest_lattice; /* nodes of the largest lattice grown */
    /* A coded board's located lattice (grid_coded.h's info; 0 otherwise): */
    uint32_t coded_read;      /* its dots read big or small */
    uint32_t coded_misread;   /* its dots reported but read as the other size than the code has there */
    uint32_t coded_thin;      /* its dots placed but too edge-on to report (grid_coded.c) */
} dc_grid_result;

/* Arena bytes dc_grid_order needs for count candidates on this target. */
size_t dc_grid_arena_bytes(uint32_t count, const dc_target *target);

/* Orders candidates onto the board. code: for a coded target its window
 * table (dc_coded_table_build of its cols x rows, E_INPUT otherwise), else
 * unused (NULL). board_to_blob must hold dc_target_dot_count(target)
 * entries: entry row * cols + col receives the index into blobs of that
 * dot, or -1 when it has none (PARTIAL). With allow_partial == 0 only FOUND
 * fills it. Returns the status (also in *res). */
dc_grid_status dc_grid_order(const dc_blob *blobs, uint32_t count, const dc_target *target,
                             const dc_coded_table *code, int allow_partial, dc_arena *arena, int32_t *board_to_blob,
                             dc_grid_result *res);

#endif
