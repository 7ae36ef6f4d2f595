/* Least-squares ellipse through dense, noise-free contour points (double).
 *
 * The points are centred and scaled to unit RMS radius, then the conic
 * A x^2 + B xy + C y^2 + D x + E y = 1 is solved by Householder QR, which
 * stays well conditioned for thin ellipses. Exact for points on an ellipse.
 */
#ifndef DC_EMU_ELLIPSE_FIT_H
#define DC_EMU_ELLIPSE_FIT_H

#include <stddef.h>

typedef struct {
    double cu, cv;    /* centre, px */
    double major;     /* full axis lengths, px */
    double minor;
    double angle_deg; /* major axis direction, [0, 180) from +u towards +v */
} dc_emu_ellipse;

#define DC_EMU_ELLIPSE_FIT_MAX_POINTS 1024 /* scratch lives on the stack (48 KiB) */

/* Fits n (5..DC_EMU_ELLIPSE_FIT_MAX_POINTS) points given as u[i], v[i]. Returns
 * 0, or -1 when the points do not determine an ellipse. */
int dc_emu_ellipse_fit(const double *u, const double *v, size_t n, dc_emu_ellipse *out);

#endif
