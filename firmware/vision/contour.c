#include "firmware/vision/contour.h"

#include <string.h>

#include "firmware/vision/canny.h"

static inline int is_free_strong(uint8_t e)
{
    return (e & (DC_EDGE_CLASS_MASK | DC_EDGE_MARK)) == DC_EDGE_STRONG;
}

void dc_contour_scan_init(dc_contour_scan *scan, uint8_t *edges, const uint8_t *active, int32_t width,
                          int32_t height)
{
    scan->edges = edges;
    scan->active = active;
    scan->width = width;
    scan->height = height;
    scan->next_y = DC_CANNY_MARGIN;
    scan->next_x = DC_CANNY_MARGIN;
}

/* Finds the next unmarked strong pixel from the scan position, visiting
 * only active blocks. Returns 0 if there is none. */
static int find_seed(dc_contour_scan *scan, int32_t *sx, int32_t *sy)
{
    int32_t w = scan->width, h = scan->height, astride = dc_canny_active_stride(w);
    int32_t x = scan->next_x;
    for (int32_t y = scan->next_y; y < h - DC_CANNY_MARGIN; y++, x = 0) {
        const uint8_t *row = scan->edges + (size_t)y * (size_t)w;
        const uint8_t *arow = scan->active + (size_t)y * (size_t)astride;
        for (int32_t b = x >> DC_CANNY_BLOCK_SHIFT; b < astride; b++) {
            if (!(arow[b] & DC_EDGE_STRONG))
                continue;
            int32_t bx = b << DC_CANNY_BLOCK_SHIFT, end = bx + DC_CANNY_BLOCK < w ? bx + DC_CANNY_BLOCK : w;
            for (bx = bx > x ? bx : x; bx < end; bx++) {
                if (is_free_strong(row[bx])) {
                    scan->next_y = y;
                    scan->next_x = bx + 1;
                    *sx = bx;
                    *sy = y;
                    return 1;
                }
            }
        }
    }
    scan->next_y = h;
    scan->next_x = 0;
    return 0;
}

int dc_contour_next(dc_contour_scan *scan, uint32_t *pixels, uint32_t cap, dc_contour *out)
{
    memset(out, 0, sizeof *out);
    int32_t sx, sy;
    if (cap == 0 || !find_seed(scan, &sx, &sy))
        return 0;
    const int32_t w = scan->width;
    static const int8_t nbx[8] = {-1, 0, 1, -1, 1, -1, 0, 1};
    static const int8_t nby[8] = {-1, -1, -1, 0, 0, 1, 1, 1};
    const ptrdiff_t nb[8] = {-(ptrdiff_t)w - 1, -(ptrdiff_t)w, -(ptrdiff_t)w + 1, -1, 1, w - 1, w, w + 1};
    uint8_t *edges = scan->edges;
    uint32_t n = 0, head = 0;
    pixels[n++] = dc_contour_pack(sx, sy);
    edges[(size_t)sy * (size_t)w + (size_t)sx] |= DC_EDGE_MARK;
    int32_t min_x = sx, max_x = sx, min_y = sy, max_y = sy;
    while (head < n) {
        uint32_t q = pixels[head++];
        int32_t qx = dc_contour_x(q), qy = dc_contour_y(q);
        min_x = qx < min_x ? qx : min_x;
        max_x = qx > max_x ? qx : max_x;
        min_y = qy < min_y ? qy : min_y;
        max_y = qy > max_y ? qy : max_y;
        uint8_t *centre = edges + (size_t)qy * (size_t)w + (size_t)qx;
        for (int k = 0; k < 8; k++) {
            uint8_t *e = centre + nb[k];
            if (!is_free_strong(*e))
                continue;
            if (n == cap) {
                out->truncated = 1;
                continue;
            }
            *e |= DC_EDGE_MARK;
            pixels[n++] = dc_contour_pack(qx + nbx[k], qy + nby[k]);
        }
    }
    out->count = n;
    out->min_x = min_x;
    out->min_y = min_y;
    out->max_x = max_x;
    out->max_y = max_y;
    return 1;
}
