/* Direct least-squares ellipse fit on subpixel edge points, in integers.
 *
 * The conic A x^2 + B xy + C y^2 + D x + E y + F = 0 is fitted under the
 * trace constraint A + C = 2 (Bookstein's family of Euclidean-invariant
 * constraints: the fit does not depend on where the ellipse is or how it is
 * turned, and every ellipse satisfies it, so no eigen-problem is needed).
 * That leaves a linear 5x5 least-squares system for (A - 1, B, D, E, F).
 *
 * Stability: the points are first centred on their mean and scaled by a
 * power of two into |x|, |y| <= 2^15 (Q15 "unit" coordinates); every design
 * column is then scaled to the same Q30 range, so the normal matrix is well
 * balanced, and products dropped by 2^13 before summing keep the int64 sums
 * from overflowing for up to DC_ELLIPSE_MAX_POINTS points (larger contours
 * are subsampled evenly). The system is solved by
 * Gaussian elimination with scaled partial pivoting on int64 rows kept at
 * 28 significant bits. */
#ifndef DC_VISION_ELLIPSE_H
#define DC_VISION_ELLIPSE_H

#include <stdint.h>

#include "common/fixed.h"
#include "firmware/vision/subpixel.h"

#define DC_ELLIPSE_MAX_POINTS 8192

typedef struct {
    dc_q16 cx, cy;       /* centre, px */
    dc_q16 major, minor; /* full axis lengths, px, major >= minor */
    dc_q16 angle_deg;    /* major axis direction from +x towards +y, [0, 180) */
    dc_q16 residual;     /* RMS Sampson distance of the points, px */
    uint32_t used;       /* points the fit used */
} dc_ellipse;

/* Fits n points. Returns 0, or -1 when there are fewer than 6 points, they
 * are degenerate (a line, a point), or the best conic is not an ellipse. */
int dc_ellipse_fit(const dc_edge_point *pts, uint32_t n, dc_ellipse *out);

/* Solves the n x n system a x = b (n <= 6; a row-major, both int64 in any
 * common scale) into x in Q28. Returns 0, or -1 when the system is singular
 * or some |x| would exceed 8. Exposed for tests. */
int dc_ellipse_solve(int64_t *a, int64_t *b, int n, int64_t *x_q28);

#endif
