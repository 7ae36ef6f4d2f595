/* What the vision tests that order grids share: fixed-point values from doubles, a
 * target from its spec (asserted valid) and a board index turned by the
 * board's rotation symmetry. Include after tests/c/test_util.h. */
#ifndef DC_TEST_GRID_TEST_UTIL_H
#define DC_TEST_GRID_TEST_UTIL_H

#include "common/arena.h"
#include "common/coded.h"
#include "common/fixed.h"
#include "common/target.h"
#include "firmware/vision/grid.h"

/* A uniform draw in [0, 1) from a linear congruential generator: the same
 * sequence on every machine for a given seed in *state. */
static inline double dc_test_urand(uint32_t *state)
{
    *state = *state * 1664525u + 1013904223u;
    return (double)(*state >> 8) / (double)(1u << 24);
}

/* Shuffles candidates and their truth together (Fisher-Yates on *state), so
 * that no test depends on the order a board was drawn in. */
static inline void dc_test_shuffle(dc_blob *blobs, int32_t *truth, uint32_t count, uint32_t *state)
{
    for (uint32_t i = count; i > 1; i--) {
        uint32_t j = (uint32_t)(dc_test_urand(state) * i) % i;
        dc_blob b = blobs[i - 1];
        int32_t tr = truth[i - 1];
        blobs[i - 1] = blobs[j];
        truth[i - 1] = truth[j];
        blobs[j] = b;
        truth[j] = tr;
    }
}

static inline dc_q16 dc_test_q16(double v) { return (dc_q16)(v >= 0 ? v * 65536.0 + 0.5 : v * 65536.0 - 0.5); }

static inline dc_target dc_test_target(const char *spec)
{
    dc_target t;
    char err[DC_TARGET_ERR_MAX];
    assert_int_equal(dc_target_parse(spec, strlen(spec), &t, err, sizeof err), 0);
    return t;
}

/* Board index k (row * cols + col) after rot quarter turns of the board
 * (2: the half turn; odd: square boards only). */
static inline int32_t dc_test_turned_index(const dc_target *t, int32_t k, int rot)
{
    int32_t r = k / t->cols, c = k % t->cols;
    if (rot & 2) {
        r = t->rows - 1 - r;
        c = t->cols - 1 - c;
    }
    if (rot & 1) {
        int32_t nr = c, nc = t->cols - 1 - r;
        r = nr;
        c = nc;
    }
    return r * t->cols + c;
}

/* dc_grid_order on a fresh arena over buf (cap bytes), with a coded
 * target's window table; asserts that all scratch is released and that the
 * peak stays within dc_grid_arena_bytes. */
static inline dc_grid_status dc_test_grid_order(const dc_blob *blobs, uint32_t count, const dc_target *t, int partial,
                                                uint8_t *buf, size_t cap, int32_t *map, dc_grid_result *res)
{
    dc_arena arena;
    dc_arena_init(&arena, buf, cap);
    size_t need = dc_grid_arena_bytes(count, t);
    assert_true(need > 0 && need < cap);
    static dc_coded_table code;
    assert_int_equal(!t->coded || dc_coded_table_build(&code, t->cols, t->rows) == 0, 1);
    dc_grid_status st = dc_grid_order(blobs, count, t, t->coded ? &code : NULL, partial, &arena, map, res);
    assert_int_equal(arena.used, 0);
    assert_true(arena.peak <= need);
    return st;
}

/* The board rotation (quarter turns; odd ones on square boards only) under
 * which every index map gives is the truth (truth[blob] = row * cols + col),
 * or -1. whole: every board dot must have a blob; else dots without one are
 * skipped, but one at least must have. */
static inline int dc_test_truth_rotation(const int32_t *truth, const dc_target *t, const int32_t *map, int whole)
{
    uint32_t total = dc_target_dot_count(t);
    for (int rot = 0; rot < 4; rot++) {
        if ((rot & 1) && t->cols != t->rows)
            continue;
        int ok = 1, any = 0;
        for (uint32_t k = 0; k < total && ok; k++) {
            if (map[k] < 0) {
                ok = !whole;
                continue;
            }
            any = 1;
            ok = truth[map[k]] == dc_test_turned_index(t, (int32_t)k, rot);
        }
        if (ok && any)
            return rot;
    }
    return -1;
}

#endif
