/* Image gradient: the binomial blur (blur.h) followed by the 3x3 Sobel
 * operator, fused into separable 5-tap passes:
 *   smoothing  [1 4 6 4 1]   (blur [1 2 1] * Sobel's [1 2 1])
 *   derivative [-1 -2 0 2 1] (blur [1 2 1] * Sobel's [-1 0 1])
 * gx = derivative along x of the vertically smoothed image, gy likewise.
 * gx > 0 where the image brightens towards +x. |gx|, |gy| <= 12240, so the
 * squared magnitude gx^2 + gy^2 <= 3.0e8 fits an int32/uint32.
 * dc_sobel_row gives every pixel but the outermost ones a gradient: where
 * the kernels reach past the frame's edge (rows and columns 1 and 2 from
 * it) they read its outermost row or column again, as if the image went on
 * unchanged beyond it. dc_sobel_at, for pixels DC_SOBEL_MARGIN inside the
 * frame, reads no replicated pixel and gives dc_sobel_row's numbers there. */
#ifndef DC_VISION_SOBEL_H
#define DC_VISION_SOBEL_H

#include <stdint.h>

#include "common/image.h"

#define DC_SOBEL_MARGIN 2
#define DC_SOBEL_MAX 12240

/* Scratch for one gradient row: two int16 rows of the image width. */
typedef struct {
    int16_t *smooth; /* vertical smoothing pass */
    int16_t *deriv;  /* vertical derivative pass */
} dc_sobel_scratch;

/* Gradient of row y (0 <= y < height; width >= 5) into gx, gy and
 * mag2 = gx^2 + gy^2, each width long, with replicated pixels past the
 * frame's edge; the first and last entries (the outermost columns) are 0. */
void dc_sobel_row(const dc_image *img, int32_t y, const dc_sobel_scratch *scratch, int16_t *gx, int16_t *gy,
                  uint32_t *mag2);

/* Gradient at one pixel, which must lie DC_SOBEL_MARGIN inside the frame. */
void dc_sobel_at(const dc_image *img, int32_t x, int32_t y, int32_t *gx, int32_t *gy);

#endif
