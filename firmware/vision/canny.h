/* Canny edges in integer arithmetic, streamed over rows.
 *
 * The gradient (sobel.h) is computed for three rows at a time in small ring
 * buffers; non-maximum suppression writes one byte per pixel into an edge
 * map, the only full-frame buffer. Thresholds are compared on squared
 * magnitudes, directions are bucketed with the tan(22.5 deg) trick, and
 * hysteresis promotes weak pixels connected to strong ones.
 *
 * Edge map byte: bits 0-1 class (DC_EDGE_WEAK / DC_EDGE_STRONG), bits 2-3 the
 * gradient direction bucket, bit 4 free for later stages (contour marks).
 * Alongside it, an activity map holds one byte per DC_CANNY_BLOCK pixels of
 * a row, the OR of the classes in the block (DC_EDGE_STRONG set when it may
 * hold a strong pixel, DC_EDGE_WEAK a weak one): later passes over the
 * (mostly empty) edge map visit only the blocks they need. */
#ifndef DC_VISION_CANNY_H
#define DC_VISION_CANNY_H

#include <stddef.h>
#include <stdint.h>

#include "common/arena.h"
#include "common/image.h"

#define DC_EDGE_WEAK 1u
#define DC_EDGE_STRONG 2u
#define DC_EDGE_CLASS_MASK 3u
#define DC_EDGE_DIR_SHIFT 2
#define DC_EDGE_DIR_MASK (3u << DC_EDGE_DIR_SHIFT)
#define DC_EDGE_MARK 0x10u

/* Direction buckets: the step (dx, dy) along the gradient that NMS and the
 * subpixel stage compare with. */
enum {
    DC_DIR_X = 0,    /* gradient near +-x: (1, 0) */
    DC_DIR_DIAG = 1, /* near +-(1, 1): (1, 1) */
    DC_DIR_Y = 2,    /* near +-y: (0, 1) */
    DC_DIR_ANTI = 3, /* near +-(1, -1): (-1, 1) */
};

#define DC_CANNY_BLOCK_SHIFT 5
#define DC_CANNY_BLOCK (1 << DC_CANNY_BLOCK_SHIFT)

/* Bytes per row of the activity map, and in all. */
static inline int32_t dc_canny_active_stride(int32_t width) { return (width + DC_CANNY_BLOCK - 1) >> DC_CANNY_BLOCK_SHIFT; }
static inline size_t dc_canny_active_bytes(int32_t width, int32_t height)
{
    return (size_t)dc_canny_active_stride(width) * (size_t)(height > 0 ? height : 0);
}

/* The outermost pixel rows and columns never become edges, so that every
 * later 8-neighbour look-up stays in the frame without bounds checks. Edges
 * reach the next line in: the gradient there comes from replicated pixels
 * (sobel.h), and non-maximum suppression compares it with its inner
 * neighbour alone, so an outline that passes between that line and the
 * frame's edge still leaves a ridge there. (The subpixel stage recomputes
 * the gradient with wider kernels and uses a point only where they fit in
 * the frame: subpixel.h, blobs.c.) */
#define DC_CANNY_MARGIN 1

typedef struct {
    uint32_t low2;  /* weak edge: squared magnitude above this */
    uint32_t high2; /* strong edge: squared magnitude above this */
    uint32_t noise2; /* estimated mean squared gradient of pure noise */
} dc_canny_thresholds;

/* Thresholds from a histogram of squared gradient magnitudes of about 64
 * rows (every other pixel). low sits 4 noise sigmas above the noise level
 * (estimated from the median, as most pixels of a board image are flat),
 * never under the gradient of a 6-grey-level step; high is twice low,
 * raised towards a third of the 99th percentile magnitude when the image
 * has strong edges (at most 6x low), and low then follows to high / 3.
 * Returns 0, or -1 when the arena is too small. */
int dc_canny_thresholds_estimate(const dc_image *img, dc_arena *arena, dc_canny_thresholds *out);

/* Direction bucket of gradient (gx, gy), |g| <= 2^16. */
static inline uint32_t dc_canny_direction(int32_t gx, int32_t gy)
{
    /* tan(22.5 deg) = 13573 / 32768 to 5e-6. */
    int32_t ax = gx < 0 ? -gx : gx, ay = gy < 0 ? -gy : gy;
    if ((int64_t)ay * 32768 < (int64_t)ax * 13573)
        return DC_DIR_X;
    if ((int64_t)ay * 13573 > (int64_t)ax * 32768)
        return DC_DIR_Y;
    return (gx ^ gy) >= 0 ? DC_DIR_DIAG : DC_DIR_ANTI;
}

/* Step (dx, dy) of a direction bucket. */
static inline void dc_canny_step(uint32_t dir, int32_t *dx, int32_t *dy)
{
    static const int8_t steps[4][2] = {{1, 0}, {1, 1}, {0, 1}, {-1, 1}};
    *dx = steps[dir & 3][0];
    *dy = steps[dir & 3][1];
}

/* Arena bytes dc_canny_edges needs besides the edge map. */
size_t dc_canny_scratch_bytes(int32_t width);

/* Non-maximum suppression and the two-level (hysteresis) threshold for the whole frame:
 * edges (width x height bytes, row stride width) gets class and direction
 * bytes, active (dc_canny_active_bytes) the activity map; no hysteresis yet.
 * Returns 0, or -1 when the arena is too small. */
int dc_canny_edges(const dc_image *img, const dc_canny_thresholds *th, dc_arena *arena, uint8_t *edges,
                   uint8_t *active);

/* Promotes every weak pixel 8-connected (through weak pixels) to a strong
 * one. stack is scratch of stack_cap entries; when it overflows, raster
 * sweeps finish the job, so the result never depends on stack_cap. The
 * map's outermost rows and columns (DC_CANNY_MARGIN) must be free of edges; the activity map is
 * kept up to date. Returns the number of promoted pixels. */
uint32_t dc_canny_hysteresis(uint8_t *edges, uint8_t *active, int32_t width, int32_t height, uint32_t *stack,
                             uint32_t stack_cap);

#endif
