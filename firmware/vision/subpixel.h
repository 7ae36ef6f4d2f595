/* Subpixel edge localisation, after Devernay: at a pixel that survived
 * non-maximum suppression, fit a parabola through the gradient magnitude of
 * the pixel and its two neighbours along canny's direction bucket (a step
 * of (1, 0), (0, 1), (1, 1) or (-1, 1)), and move the point to the
 * parabola's vertex along that step. The point lies on the edge curve
 * whichever line crosses it; sampling along the diagonals (rather than
 * Devernay's x or y only) keeps the samples near the edge's normal, which
 * measured 4% lower centre RMS on the benchmark renders.
 *
 * Two choices differ from the textbook version, both measured on renders:
 * - The parabola is fitted to log |g| rather than |g|: across a blurred
 *   straight edge |g| is close to a Gaussian, whose logarithm is exactly a
 *   parabola, so the vertex barely depends on the subpixel phase (|g| itself
 *   leaves a phase bias of ~0.02 px). log2 comes from a 257-entry table.
 *   What remains (pixel locking: the vertex off the edge by an odd,
 *   periodic function of the edge's subpixel phase, up to 0.022 step on
 *   sharp axis-aligned edges, 0.001 at blur 0.8 px) is taken off by
 *   dc_subpixel_unlock, from tables of (vertex, bend) derived offline from
 *   a model of the edge (tests/bench/gen_subpixel_bias.py). On sharp
 *   renders (blur 0) it cut the board-mean centre error's swing with the
 *   phase from 0.0020 to 0.0007 px and the rigs' noise-free centre RMS by
 *   38-49%. At blur 0.8 px (optical, before the pixel's area) the bias
 *   it removes is only ~0.001 step.
 * - The gradient here is recomputed from the source pixels, and for dots
 *   large enough with wider 9-tap binomial kernels (smoothing sigma^2 = 2)
 *   than the streaming canny pass uses: edges are sparse, and the wider
 *   support averages more of the noise (on the benchmark renders the centre
 *   RMS drops by ~10%). The vertex may then lie up to one pixel from the
 *   canny pixel. Dots narrower than ~10 px would feel their opposite edge
 *   through 9 taps, so they keep the 5-tap kernels of sobel.h; edges
 *   blurred wider than sigma ~1.2 px sample their neighbours two steps out
 *   (measured on renders: blur 2 px, centre RMS 0.022 -> 0.016 px). */
#ifndef DC_VISION_SUBPIXEL_H
#define DC_VISION_SUBPIXEL_H

#include <stdint.h>

#include "common/fixed.h"
#include "common/image.h"

/* Distance from the border a pixel needs for dc_subpixel_edge at the wide
 * scales: 4 for the 9-tap kernels plus 1 for the neighbours (2 for
 * DC_SUBPIXEL_FAR, which falls back to one step nearer the border); the
 * narrow scale's 5-tap kernels need DC_SUBPIXEL_NARROW_MARGIN. The canny
 * pass finds edge pixels closer to the frame's edge than that (canny.h):
 * their points are not measured (dc_subpixel_fits), for a gradient from
 * pixels the frame does not hold would move them. */
#define DC_SUBPIXEL_MARGIN 5
#define DC_SUBPIXEL_NARROW_MARGIN 3

/* Kernel support and sample spacing of dc_subpixel_edge. */
typedef enum {
    DC_SUBPIXEL_NARROW = 0, /* 5-tap kernels, neighbours 1 step away: dots under ~10 px */
    DC_SUBPIXEL_WIDE = 1,   /* 9-tap kernels, neighbours 1 step away: the usual case */
    DC_SUBPIXEL_FAR = 2,    /* 9-tap kernels, neighbours 2 steps away: blurred edges, whose
                             * flat magnitude peak makes 1-step samples too alike */
} dc_subpixel_scale;

typedef struct {
    dc_q16 x, y;    /* subpixel position, px (centre of pixel (0, 0) = (0, 0)) */
    int16_t gx, gy; /* gradient at the pixel in sobel.h units (9-tap: over its extra gain 256) */
    uint32_t mag2;  /* gx^2 + gy^2 */
    int32_t bend;   /* second difference of log2 |g|^2 over the samples, Q16, < 0 at a peak:
                     * about -2 / (sigma^2 ln 2) per step^2 for an edge profile of sigma px */
} dc_edge_point;

/* log2(v) in Q16.16 for v >= 1 (0 for v == 0); error below 2^-16. */
int32_t dc_subpixel_log2_q16(uint64_t v);

/* Vertex offset along the step, in Q16 px within [-1, 1], of the parabola
 * through (-1, log m_before), (0, log m_here), (1, log m_after); 0 when the
 * three do not bend down (no maximum). */
dc_q16 dc_subpixel_offset(uint64_t mag2_before, uint64_t mag2_here, uint64_t mag2_after);

/* The vertex offset t (Q16 steps) of dc_subpixel_offset corrected for pixel
 * locking: the log-parabola's bias against the true offset of a blurred
 * straight edge along a pixel axis (diagonal = 0) or at 45 deg (diagonal = 1),
 * given the samples' bend (dc_subpixel_bend) and the scale whose kernels
 * and spacing made them; tables from tests/bench/gen_subpixel_bias.py.
 * Unchanged for |t| >= 1/2 or bend >= 0. */
dc_q16 dc_subpixel_unlock(dc_q16 t, int32_t bend, dc_subpixel_scale scale, int diagonal);

/* Gradient at (x, y) with the 9-tap kernels, unscaled (smoothing gain 256):
 * |gx|, |gy| <= 255 * 35 * 256. (x, y) must lie 4 px inside the frame. */
void dc_subpixel_gradient(const dc_image *img, int32_t x, int32_t y, int32_t *gx, int32_t *gy);

/* The subpixel point of edge pixel (x, y) with canny direction bucket dir,
 * at the given scale; dc_subpixel_fits must hold for (x, y) (DC_SUBPIXEL_FAR
 * falls back to DC_SUBPIXEL_WIDE closer than one more px). */
void dc_subpixel_edge(const dc_image *img, int32_t x, int32_t y, uint32_t dir, dc_subpixel_scale scale,
                      dc_edge_point *out);

/* Whether dc_subpixel_edge's support at this scale, around (x, y), lies in
 * a width x height frame. */
static inline int dc_subpixel_fits(int32_t width, int32_t height, int32_t x, int32_t y, dc_subpixel_scale scale)
{
    int32_t m = scale == DC_SUBPIXEL_NARROW ? DC_SUBPIXEL_NARROW_MARGIN : DC_SUBPIXEL_MARGIN;
    return x >= m && y >= m && x < width - m && y < height - m;
}

/* Second difference of log2 of three squared magnitudes, Q16 (the bend
 * dc_subpixel_offset fits its parabola to). */
int32_t dc_subpixel_bend(uint64_t mag2_before, uint64_t mag2_here, uint64_t mag2_after);

#endif
