/* Shared between the renderer's stages; not part of its interface. */
#ifndef DC_EMU_RENDER_INTERNAL_H
#define DC_EMU_RENDER_INTERNAL_H

#include "firmware/hal/emu/render/raymap.h"
#include "firmware/hal/emu/render/render.h"

#define DC_NOISE_TABLE_BITS 16
/* Blur radius ceil(4 sigma) + 1 for sigma <= 16 px. */
#define DC_BLUR_MAX_RADIUS 65
/* Row stride of the blur's tap tables: 2 radius + 1 taps, padded with
 * zeros to a multiple of 4 (and the whole to 8) for vector loops. */
#define DC_BLUR_TAPS 136
#define DC_NOISE_TABLE_SIZE (1 << DC_NOISE_TABLE_BITS)

struct dc_renderer {
    dc_emu_camera cam;
    dc_emu_raymap rays;
    float *scene;        /* width x height radiance */
    float *tmp;          /* width x height blur scratch */
    float *corr;         /* width x height blur correction of supersampled pixels; all 0 between frames */
    /* The frame's blur (blur_radius 0: none). blur_cell[a * DC_BLUR_TAPS + R + d]
     * is what a cell at sample offset x_a (column a of ss) gives a pixel d
     * columns away, per unit of its radiance and per axis: the pixel box blurred
     * by G_sigma and averaged over the cell (1/ss wide). blur_pixel[R + d] is
     * its mean over the ss cells of a pixel: the separable kernel of the blur
     * of uniform pixels. */
    int32_t blur_radius, blur_ss;
    float *blur_cell;    /* DC_RENDER_MAX_SUPERSAMPLE x DC_BLUR_TAPS */
    float *blur_tail;    /* blur_tail[a] = sum of blur_cell[a'] over a' >= a */
    float *blur_rows;    /* DC_RENDER_MAX_SUPERSAMPLE x DC_BLUR_TAPS splat scratch */
    float *blur_out;     /* DC_BLUR_TAPS x DC_BLUR_TAPS splat scratch */
    float *blur_line;    /* 2 width + 2 DC_BLUR_MAX_RADIUS: a padded image row and its blur */
    float blur_delta[DC_RENDER_MAX_SUPERSAMPLE * DC_RENDER_MAX_SUPERSAMPLE]; /* splat scratch */
    float blur_pixel[DC_BLUR_TAPS];
    /* One supersampled pixel's cells, row by row: mean radiance, and first
     * moments of the radiance about the cell centre along u and v (grey
     * level x px; not 0 only in cells cut by an edge). */
    float cells[DC_RENDER_MAX_SUPERSAMPLE * DC_RENDER_MAX_SUPERSAMPLE];
    float cells_mu[DC_RENDER_MAX_SUPERSAMPLE * DC_RENDER_MAX_SUPERSAMPLE];
    float cells_mv[DC_RENDER_MAX_SUPERSAMPLE * DC_RENDER_MAX_SUPERSAMPLE];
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

/* The blur in the physical order, optics before pixel integration: pixel i
 * sees the scene through P = box (*) G_sigma, separable, so
 *   value(i) = integral of radiance(y) P(i - y) dy.
 * Coverage stores each pixel's mean c_j; the blur convolves that image with
 * blur_pixel (exact for pixels of one radiance) and adds, for every
 * supersampled pixel, the splatted difference its cells make (C = cell,
 * offsets ix - jx and iy - jy):
 *   corr(i) = sum_ab [(v_ab - c_j) C(a) C(b) - mu_ab C'(a) C(b) - mv_ab C(a) C'(b)] / ss^2,
 * the moment terms placing a cut cell's light at its centroid (to first
 * order) rather than at the cell's centre; C' is taken by differences of C
 * over neighbouring cells (second order in the cell size).
 * dc_render_blur_prepare sets the frame's tables (before coverage),
 * dc_render_splat accumulates one pixel's correction into r->corr from
 * r->cells, r->cells_mu and r->cells_mv. */
void dc_render_blur_prepare(dc_renderer *r, double sigma, int32_t ss);
void dc_render_splat(dc_renderer *r, int32_t i, int32_t j, float mean);
/* Blurs r->scene in place with the prepared kernel and adds (and clears)
 * r->corr; tiles whose whole neighbourhood is uniform are left alone, since
 * blurring a constant changes nothing and no correction reaches them. */
void dc_render_blur(dc_renderer *r);
void dc_render_finish(const dc_renderer *r, const dc_render_params *p, uint8_t *out, int32_t stride);
/* The lit image before noise and rounding, width x height floats. */
void dc_render_finish_float(const dc_renderer *r, float *out);
void dc_emu_noise_table_init(float *table);

#endif
