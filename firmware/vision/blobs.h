/* Dot candidates: every closed edge contour that fits an ellipse, found by
 * blur -> sobel -> canny -> subpixel edges -> contours -> ellipse fit.
 * A dot whose outline comes within a pixel of the frame's edge is measured
 * (from the points whose kernels fit in the frame); one that the frame's
 * edge cuts never is. Integer only; scratch comes from the caller's arena. */
#ifndef DC_VISION_BLOBS_H
#define DC_VISION_BLOBS_H

#include <stddef.h>
#include <stdint.h>

#include "common/arena.h"
#include "common/fixed.h"
#include "common/image.h"

typedef enum {
    DC_POLARITY_ANY = 0,   /* accept both; the grid stage picks the majority */
    DC_POLARITY_DARK = 1,  /* dark dots on a light board */
    DC_POLARITY_LIGHT = 2, /* light dots on a dark board */
} dc_polarity;

/* One ellipse candidate. Pixel convention: centre of the top-left pixel is (0, 0). */
typedef struct {
    dc_q16 u, v;          /* ellipse centre, px */
    dc_q16 major, minor;  /* full axis lengths (diameters), px, major >= minor */
    dc_q16 angle_deg;     /* major axis direction from +u towards +v, [0, 180) */
    dc_q16 residual;      /* RMS distance of the edge points from the ellipse, px */
    uint16_t contrast;    /* grey-level difference between inside and outside */
    uint16_t edge_points; /* subpixel edge points used by the fit */
    uint8_t polarity;     /* DC_POLARITY_DARK or DC_POLARITY_LIGHT */
    uint8_t clipped;      /* always 0: a dot the frame's edge cuts is never a candidate
                           * (dc_blob_stats.rejected_clipped); kept for layout */
} dc_blob;

typedef struct {
    dc_polarity polarity; /* which dots to look for */
    int32_t min_radius_px; /* 0: default 2 px */
    int32_t max_radius_px; /* 0: no limit but the frame */
} dc_blob_params;

/* Arena bytes dc_find_blobs needs for a width x height frame, with room for
 * max_blobs candidates. */
size_t dc_find_blobs_arena_bytes(int32_t width, int32_t height, uint32_t max_blobs);

/* Finds up to blobs_cap candidates, in raster order of their contours'
 * first pixel (further ones are counted in dc_blob_stats.dropped_cap).
 * Returns the number found (>= 0; 0 for a blank, saturated or tiny frame),
 * or a negative DC_BLOBS_E* code. Needs dc_find_blobs_arena_bytes of arena
 * (about 1.1 bytes per pixel) and releases all of it before returning. */
int32_t dc_find_blobs(const dc_image *img, const dc_blob_params *params, dc_arena *arena, dc_blob *blobs,
                      uint32_t blobs_cap);

/* What one dc_find_blobs_ex call saw, for status reports and tuning. */
typedef struct {
    uint32_t low2, high2;       /* canny thresholds used (squared sobel.h units) */
    uint32_t noise2;            /* estimated mean squared gradient of the noise */
    uint32_t edge_pixels;       /* strong edge pixels after hysteresis */
    uint32_t contours;          /* connected edge components examined */
    uint32_t rejected_shape;    /* too small/large, open, truncated or not an ellipse */
    uint32_t rejected_polarity; /* mixed or unwanted polarity, or no contrast */
    uint32_t rejected_clipped;  /* edge contour open at the frame's edge, or crossing its first
                                 * usable line (blobs.c): cut, centre not measurable */
    uint32_t dropped_cap;       /* accepted candidates beyond blobs_cap */
    size_t arena_peak;          /* peak arena bytes of the call, above the arena's use at entry */
} dc_blob_stats;

/* dc_find_blobs, also filling *stats when stats is not NULL. */
int32_t dc_find_blobs_ex(const dc_image *img, const dc_blob_params *params, dc_arena *arena, dc_blob *blobs,
                         uint32_t blobs_cap, dc_blob_stats *stats);

#define DC_BLOBS_E_ARENA (-1) /* the arena is too small for this frame */
#define DC_BLOBS_E_IMAGE (-2) /* invalid image view */

#endif
