/* Shared between the renderer's stages; not part of its interface. */
#ifndef DC_EMU_RENDER_INTERNAL_H
#define DC_EMU_RENDER_INTERNAL_H

#include "firmware/hal/emu/render/raymap.h"
#include "firmware/hal/emu/render/render.h"

#define DC_NOISE_TABLE_BITS 16
#define DC_NOISE_TABLE_SIZE (1 << DC_NOISE_TABLE_BITS)

struct dc_renderer {
    dc_emu_camera cam;
    dc_emu_raymap rays;
    float *scene;        /* width x height radiance */
    float *tmp;          /* width x height blur scratch */
    float *col_tables;   /* 4 x width: texture A, C and light G, V terms per column */
    float *row_tables;   /* 4 x height: texture B, D and light G, V terms per row */
    float *noise_table;  /* standard normal quantiles, unit variance */
    double *tile_board;  /* (DC_RENDER_TILE + 1)^2 x 3: board points of a tile's corners */
    double *tile_dots;   /* DC_TARGET_MAX_DOTS x 3: dots (x, y, radius) that may touch one tile */
    double *candidates;  /* DC_TARGET_MAX_DOTS x 5: dots that may touch one pixel */
    uint8_t *tile_uniform; /* per pixel tile: 1 when every pixel holds tile_value */
    float *tile_value;
    int64_t supersampled;
};

/* Ray (x, y, 1) -> board homogeneous (X', Y', W'); W' = 1/depth along the
 * ray, so W' > 0 exactly when the ray meets the plane in front. */
typedef struct {
    double m[9];
} dc_emu_ray_to_board;

int dc_emu_ray_to_board_init(dc_emu_ray_to_board *h, const dc_emu_pose *pose);

/* Board points of the ss x ss samples of pixel (i, j); returns 0, or -1 when
 * part of the pixel does not see the plane. */
int dc_emu_pixel_samples(const dc_renderer *r, const dc_emu_ray_to_board *h, int32_t i, int32_t j, int32_t ss,
                     double *xy);

/* Scene radiance (unlit grey levels) into r->scene. */
int dc_render_coverage(dc_renderer *r, const dc_emu_board *board, const dc_emu_pose *pose, const dc_render_params *p);

/* Per-column and per-row tables for texture and light of one frame. */
void dc_render_fields(dc_renderer *r, const dc_render_params *p);
static inline float dc_emu_background_at(const dc_renderer *r, double base, int32_t i, int32_t j)
{
    const float *ct = r->col_tables, *rt = r->row_tables;
    int32_t w = r->cam.width, h = r->cam.height;
    return (float)base + ct[i] + rt[j] + ct[w + i] * rt[h + j];
}

/* Blurs r->scene in place; tiles whose whole neighbourhood is uniform are
 * left alone, since blurring a constant changes nothing. */
void dc_render_blur(dc_renderer *r, double sigma);
void dc_render_finish(const dc_renderer *r, const dc_render_params *p, uint8_t *out, int32_t stride);
void dc_emu_noise_table_init(float *table);

#endif
