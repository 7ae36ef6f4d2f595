/* Gaussian smoothing by the 5-tap binomial kernel [1 4 6 4 1] (sigma = 1 px),
 * one row at a time so that no full-frame intermediate image is needed.
 * Sums are kept unnormalised (gain 16 per pass): dividing would throw away
 * the fractional bits the subpixel stage needs. */
#ifndef DC_VISION_BLUR_H
#define DC_VISION_BLUR_H

#include <stdint.h>

#include "common/image.h"

/* Gain of one binomial pass. */
#define DC_BLUR_GAIN 16

/* Vertical pass: out[x] = r0 + 4 r1 + 6 r2 + 4 r3 + r4 for x in [0, n),
 * where rows[k] points at source row y - 2 + k. |out| <= 4080. */
void dc_blur_column5_u8(const uint8_t *const rows[5], int32_t n, int16_t *out);

/* Horizontal pass on an int16 row: out[x] = sum of in[x - 2 .. x + 2] with
 * the binomial weights, for x in [2, n - 3]; out[0, 1, n - 2, n - 1] = 0.
 * The caller keeps |in| <= 2047 * 4 so that 16 |in| fits in int16. */
void dc_blur_row5_i16(const int16_t *in, int32_t n, int16_t *out);

/* Binomial blur of a whole image into out (width x height, stride width),
 * rounded back to 8 bits; border pixels within 2 px of the edge are copied.
 * Used by tests and tools; the detector streams rows instead. */
void dc_blur_image(const dc_image *img, uint8_t *out);

#endif
