/* Contour linking: groups the strong pixels of a canny edge map (after
 * hysteresis) into 8-connected components, one per call, in raster order of
 * their first pixel. Every collected pixel gets DC_EDGE_MARK in the map, so
 * a second scan never returns it again. A component longer than the
 * caller's buffer comes back truncated; its remaining pixels come back
 * later as further components (all of them junk for a dot detector, which
 * rejects truncated pieces). */
#ifndef DC_VISION_CONTOUR_H
#define DC_VISION_CONTOUR_H

#include <stdint.h>

typedef struct {
    uint8_t *edges;        /* width x height, stride width; see canny.h */
    const uint8_t *active; /* the activity map of canny.h */
    int32_t width, height;
    int32_t next_y, next_x; /* where the raster scan resumes */
} dc_contour_scan;

typedef struct {
    uint32_t count;       /* pixels written to the caller's buffer */
    int32_t min_x, min_y; /* bounding box, inclusive */
    int32_t max_x, max_y;
    uint8_t truncated; /* the component did not fit the buffer */
} dc_contour;

/* A contour pixel: x in the low 16 bits, y in the high 16 (frames are at
 * most 8192 wide and high). */
static inline uint32_t dc_contour_pack(int32_t x, int32_t y) { return (uint32_t)x | ((uint32_t)y << 16); }
static inline int32_t dc_contour_x(uint32_t p) { return (int32_t)(p & 0xFFFFu); }
static inline int32_t dc_contour_y(uint32_t p) { return (int32_t)(p >> 16); }

/* The map's outermost rows and columns (DC_CANNY_MARGIN) must hold no
 * edges (dc_canny_edges guarantees it), so neighbour look-ups need no
 * bounds checks. */
void dc_contour_scan_init(dc_contour_scan *scan, uint8_t *edges, const uint8_t *active, int32_t width,
                          int32_t height);

/* The next component: its pixels (dc_contour_pack) in pixels[0 .. cap),
 * breadth-first from its first pixel. Returns 0 when the map holds no more
 * unmarked strong pixels (out->count is then 0), else 1. */
int dc_contour_next(dc_contour_scan *scan, uint32_t *pixels, uint32_t cap, dc_contour *out);

#endif
