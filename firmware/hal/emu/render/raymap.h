/* Per-camera cache of exact undistorted rays at pixel corners.
 *
 * Corner (k, l) sits at pixel position (k - 1.5, l - 1.5): corner (1, 1) is
 * the top-left corner of pixel (0, 0), and one extra ring of corners around
 * the image lets interpolation use a 4x4 neighbourhood everywhere. Rays are
 * filled lazily, DC_EMU_RAYMAP_TILE x DC_EMU_RAYMAP_TILE corners at a time, by
 * Newton inversion of the distortion, so a camera only pays for the parts of
 * the image where dots are drawn.
 *
 * For the conservative tests of the renderer each pixel tile of
 * DC_RENDER_TILE pixels also gets a bounding box of its rays (computed at
 * create time from its corners and edge midpoints, widened by the measured
 * curvature of the edges).
 */
#ifndef DC_EMU_RAYMAP_H
#define DC_EMU_RAYMAP_H

#include <stdint.h>

#include "firmware/hal/emu/render/camera_model.h"

#define DC_EMU_RAYMAP_TILE 16
#define DC_RENDER_TILE 16

typedef struct {
    int32_t cw, ch;          /* corners per row and column: width + 3, height + 3 */
    int32_t ctx, cty;        /* corner tiles */
    double *xy;              /* 2 * cw * ch */
    uint8_t *done;           /* ctx * cty flags */
    int32_t ptx, pty;        /* pixel tiles */
    double *tile_box;        /* 4 per pixel tile: x_min, x_max, y_min, y_max of rays */
    int32_t failed;          /* set when the distortion could not be inverted */
} dc_emu_raymap;

/* Allocates and computes the tile boxes; returns 0, or -1 (memory, or a
 * distortion that is not invertible over the image). */
int dc_emu_raymap_init(dc_emu_raymap *map, const dc_emu_camera *cam);
void dc_emu_raymap_free(dc_emu_raymap *map);

/* Makes sure corners [k0, k1] x [l0, l1] (clamped to the grid) are filled.
 * Returns 0, or -1 when Newton failed somewhere. */
int dc_emu_raymap_ensure(dc_emu_raymap *map, const dc_emu_camera *cam, int32_t k0, int32_t l0, int32_t k1, int32_t l1);

static inline const double *dc_emu_raymap_at(const dc_emu_raymap *map, int32_t k, int32_t l)
{
    return map->xy + 2 * ((int64_t)l * map->cw + k);
}

#endif
