#include "firmware/hal/emu/render/raymap.h"

#include <math.h>
#include <stdlib.h>

/* Where a tile of size that starts at start ends, cut at limit. */
static int32_t tile_end(int32_t start, int32_t size, int32_t limit)
{
    return start + size < limit ? start + size : limit;
}

static int fill_tile(dc_emu_raymap *map, const dc_emu_camera *cam, int32_t tx, int32_t ty)
{
    int32_t k0 = tx * DC_EMU_RAYMAP_TILE, l0 = ty * DC_EMU_RAYMAP_TILE;
    int32_t k1 = tile_end(k0, DC_EMU_RAYMAP_TILE, map->cw), l1 = tile_end(l0, DC_EMU_RAYMAP_TILE, map->ch);
    for (int32_t l = l0; l < l1; l++) {
        double gx = 0.0, gy = 0.0;
        for (int32_t k = k0; k < k1; k++) {
            double u = k - 1.5, v = l - 1.5;
            if (k == k0)
                dc_emu_camera_from_pixel(cam, u, v, &gx, &gy);
            double *out = map->xy + 2 * ((int64_t)l * map->cw + k);
            /* The left neighbour's ray is a far better start than the
             * distorted point; fall back to the latter if it fails. */
            if (dc_emu_camera_undistort_from(cam, u, v, gx, gy, &out[0], &out[1]) < 0 &&
                dc_emu_camera_undistort(cam, u, v, &out[0], &out[1]) < 0) {
                map->failed = 1;
                return -1;
            }
            gx = out[0];
            gy = out[1];
        }
    }
    map->done[ty * map->ctx + tx] = 1;
    return 0;
}

int dc_emu_raymap_ensure(dc_emu_raymap *map, const dc_emu_camera *cam, int32_t k0, int32_t l0, int32_t k1, int32_t l1)
{
    if (map->failed)
        return -1;
    if (k0 < 0)
        k0 = 0;
    if (l0 < 0)
        l0 = 0;
    if (k1 > map->cw - 1)
        k1 = map->cw - 1;
    if (l1 > map->ch - 1)
        l1 = map->ch - 1;
    for (int32_t ty = l0 / DC_EMU_RAYMAP_TILE; ty <= l1 / DC_EMU_RAYMAP_TILE; ty++)
        for (int32_t tx = k0 / DC_EMU_RAYMAP_TILE; tx <= k1 / DC_EMU_RAYMAP_TILE; tx++)
            if (!map->done[ty * map->ctx + tx] && fill_tile(map, cam, tx, ty) != 0)
                return -1;
    return 0;
}

static int ray_at(const dc_emu_camera *cam, double u, double v, double *x, double *y)
{
    return dc_emu_camera_undistort(cam, u, v, x, y) < 0 ? -1 : 0;
}

/* Box of a tile's rays from its corners and edge midpoints; each edge's
 * midpoint deviation from its chord (the edge's sagitta) widens the box
 * twice over, which bounds smooth edges with room to spare. */
static int tile_box(const dc_emu_camera *cam, double u0, double v0, double u1, double v1, double box[4])
{
    double pu[8] = {u0, 0.5 * (u0 + u1), u1, u1, u1, 0.5 * (u0 + u1), u0, u0};
    double pv[8] = {v0, v0, v0, 0.5 * (v0 + v1), v1, v1, v1, 0.5 * (v0 + v1)};
    double x[8], y[8];
    for (int i = 0; i < 8; i++)
        if (ray_at(cam, pu[i], pv[i], &x[i], &y[i]) != 0)
            return -1;
    double sag = 0.0;
    for (int e = 0; e < 4; e++) {
        int a = 2 * e, m = 2 * e + 1, b = (2 * e + 2) % 8;
        double dx = x[m] - 0.5 * (x[a] + x[b]), dy = y[m] - 0.5 * (y[a] + y[b]);
        sag = fmax(sag, fabs(dx) + fabs(dy));
    }
    box[0] = box[2] = INFINITY;
    box[1] = box[3] = -INFINITY;
    for (int i = 0; i < 8; i++) {
        box[0] = fmin(box[0], x[i]);
        box[1] = fmax(box[1], x[i]);
        box[2] = fmin(box[2], y[i]);
        box[3] = fmax(box[3], y[i]);
    }
    /* Plus a hundredth of a pixel for rounding. */
    double pad = 2.0 * sag + 0.01 / fmin(cam->fx, cam->fy);
    box[0] -= pad;
    box[1] += pad;
    box[2] -= pad;
    box[3] += pad;
    return 0;
}

int dc_emu_raymap_init(dc_emu_raymap *map, const dc_emu_camera *cam)
{
    dc_emu_raymap m = {0};
    m.cw = cam->width + 3;
    m.ch = cam->height + 3;
    m.ctx = (m.cw + DC_EMU_RAYMAP_TILE - 1) / DC_EMU_RAYMAP_TILE;
    m.cty = (m.ch + DC_EMU_RAYMAP_TILE - 1) / DC_EMU_RAYMAP_TILE;
    m.ptx = (cam->width + DC_RENDER_TILE - 1) / DC_RENDER_TILE;
    m.pty = (cam->height + DC_RENDER_TILE - 1) / DC_RENDER_TILE;
    m.xy = malloc(sizeof(double) * 2 * (size_t)m.cw * (size_t)m.ch);
    m.done = calloc((size_t)m.ctx * (size_t)m.cty, 1);
    m.tile_box = malloc(sizeof(double) * 4 * (size_t)m.ptx * (size_t)m.pty);
    if (m.xy == NULL || m.done == NULL || m.tile_box == NULL) {
        dc_emu_raymap_free(&m);
        return -1;
    }
    for (int32_t ty = 0; ty < m.pty; ty++)
        for (int32_t tx = 0; tx < m.ptx; tx++) {
            int32_t x0 = tx * DC_RENDER_TILE, y0 = ty * DC_RENDER_TILE;
            int32_t x1 = tile_end(x0, DC_RENDER_TILE, cam->width), y1 = tile_end(y0, DC_RENDER_TILE, cam->height);
            double *box = m.tile_box + 4 * ((size_t)ty * m.ptx + tx);
            if (tile_box(cam, x0 - 0.5, y0 - 0.5, x1 - 0.5, y1 - 0.5, box) != 0) {
                dc_emu_raymap_free(&m);
                return -1;
            }
        }
    *map = m;
    return 0;
}

void dc_emu_raymap_free(dc_emu_raymap *map)
{
    free(map->xy);
    free(map->done);
    free(map->tile_box);
    map->xy = NULL;
    map->done = NULL;
    map->tile_box = NULL;
}
