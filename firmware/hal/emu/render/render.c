#include "firmware/hal/emu/render/render.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "firmware/hal/emu/render/render_internal.h"

static int fail(char *err, size_t cap, const char *msg)
{
    if (err != NULL && cap > 0)
        snprintf(err, cap, "%s", msg);
    return -1;
}

void dc_render_params_default(dc_render_params *p)
{
    p->supersample = 8;
    p->dark = 40.0;
    p->bright = 210.0;
    p->light_dots = 0;
    p->background = 90.0;
    p->texture = 0.0;
    p->light = 0.3;
    p->blur_sigma = 0.8;
    p->noise_sigma = 2.0;
    p->seed = 1;
    p->noise_seed = 0;
}

static int level_ok(double v) { return isfinite(v) && v >= 0.0 && v <= 255.0; }

int dc_render_params_validate(const dc_render_params *p, char *err, size_t err_cap)
{
    if (p == NULL)
        return fail(err, err_cap, "render parameters are missing");
    if (p->supersample < 1 || p->supersample > DC_RENDER_MAX_SUPERSAMPLE)
        return fail(err, err_cap, "supersample must be 1..32");
    if (!level_ok(p->dark) || !level_ok(p->bright) || !level_ok(p->background))
        return fail(err, err_cap, "dark, bright and background must be grey levels 0..255");
    if (!(isfinite(p->texture) && p->texture >= 0.0 && p->texture <= 255.0))
        return fail(err, err_cap, "texture must be 0..255 grey levels");
    if (!(isfinite(p->light) && p->light >= 0.0 && p->light <= 1.0))
        return fail(err, err_cap, "light must be 0..1");
    if (!(isfinite(p->blur_sigma) && p->blur_sigma >= 0.0 && p->blur_sigma <= 16.0))
        return fail(err, err_cap, "blur sigma must be 0..16 px");
    if (!(isfinite(p->noise_sigma) && p->noise_sigma >= 0.0 && p->noise_sigma <= 100.0))
        return fail(err, err_cap, "noise sigma must be 0..100 grey levels");
    return 0;
}

dc_renderer *dc_renderer_create(const dc_emu_camera *cam, char *err, size_t err_cap)
{
    if (dc_emu_camera_validate(cam, err, err_cap) != 0)
        return NULL;
    dc_renderer *r = calloc(1, sizeof *r);
    if (r == NULL) {
        fail(err, err_cap, "out of memory");
        return NULL;
    }
    r->cam = *cam;
    size_t px = (size_t)cam->width * (size_t)cam->height;
    size_t side = (size_t)(DC_RENDER_TILE + 1) * (DC_RENDER_TILE + 1);
    r->scene = malloc(sizeof(float) * px);
    r->tmp = malloc(sizeof(float) * px);
    r->corr = calloc(px, sizeof(float));
    r->blur_cell = malloc(sizeof(float) * DC_RENDER_MAX_SUPERSAMPLE * DC_BLUR_TAPS);
    r->blur_tail = malloc(sizeof(float) * DC_RENDER_MAX_SUPERSAMPLE * DC_BLUR_TAPS);
    r->blur_rows = malloc(sizeof(float) * DC_RENDER_MAX_SUPERSAMPLE * DC_BLUR_TAPS);
    r->blur_out = malloc(sizeof(float) * DC_BLUR_TAPS * DC_BLUR_TAPS);
    r->blur_line = malloc(sizeof(float) * (2 * (size_t)cam->width + 2 * DC_BLUR_MAX_RADIUS));
    r->col_tables = malloc(sizeof(float) * 4 * (size_t)cam->width);
    r->row_tables = malloc(sizeof(float) * 4 * (size_t)cam->height);
    r->noise_table = malloc(sizeof(float) * DC_NOISE_TABLE_SIZE);
    r->tile_board = malloc(sizeof(double) * 3 * side);
    r->tile_dots = malloc(sizeof(double) * 3 * DC_TARGET_MAX_DOTS);
    r->candidates = malloc(sizeof(double) * 5 * DC_TARGET_MAX_DOTS);
    size_t tiles = (size_t)((cam->width + DC_RENDER_TILE - 1) / DC_RENDER_TILE) *
                   (size_t)((cam->height + DC_RENDER_TILE - 1) / DC_RENDER_TILE);
    r->tile_uniform = malloc(tiles);
    r->tile_value = malloc(sizeof(float) * tiles);
    if (r->scene == NULL || r->tmp == NULL || r->corr == NULL || r->blur_cell == NULL || r->blur_tail == NULL ||
        r->blur_rows == NULL || r->blur_out == NULL || r->blur_line == NULL || r->col_tables == NULL ||
        r->row_tables == NULL || r->noise_table == NULL || r->tile_board == NULL || r->candidates == NULL ||
        r->tile_dots == NULL || r->tile_uniform == NULL || r->tile_value == NULL) {
        dc_renderer_destroy(r);
        fail(err, err_cap, "out of memory");
        return NULL;
    }
    if (dc_emu_raymap_init(&r->rays, cam) != 0) {
        dc_renderer_destroy(r);
        fail(err, err_cap, "camera distortion cannot be inverted over the image (or out of memory)");
        return NULL;
    }
    dc_emu_noise_table_init(r->noise_table);
    return r;
}

void dc_renderer_destroy(dc_renderer *r)
{
    if (r == NULL)
        return;
    dc_emu_raymap_free(&r->rays);
    free(r->scene);
    free(r->tmp);
    free(r->corr);
    free(r->blur_cell);
    free(r->blur_tail);
    free(r->blur_rows);
    free(r->blur_out);
    free(r->blur_line);
    free(r->col_tables);
    free(r->row_tables);
    free(r->noise_table);
    free(r->tile_board);
    free(r->candidates);
    free(r->tile_dots);
    free(r->tile_uniform);
    free(r->tile_value);
    free(r);
}

const dc_emu_camera *dc_renderer_camera(const dc_renderer *r) { return &r->cam; }
const float *dc_renderer_scene(const dc_renderer *r) { return r->scene; }
int64_t dc_renderer_supersampled(const dc_renderer *r) { return r->supersampled; }

static int pose_ok(const dc_emu_pose *pose)
{
    for (int i = 0; i < 9; i++)
        if (!isfinite(pose->R[i]))
            return 0;
    for (int i = 0; i < 3; i++)
        if (!isfinite(pose->t[i]))
            return 0;
    return 1;
}

/* Everything up to the light: coverage, then the optics blur. */
static int render_lit_scene(dc_renderer *r, const dc_emu_board *board, const dc_emu_pose *pose,
                            const dc_render_params *p, char *err, size_t err_cap)
{
    if (!pose_ok(pose))
        return fail(err, err_cap, "pose must be finite");
    if (dc_render_params_validate(p, err, err_cap) != 0)
        return -1;
    dc_render_fields(r, p);
    dc_render_blur_prepare(r, p->blur_sigma, p->supersample);
    if (dc_render_coverage(r, board, pose, p) != 0) {
        /* Keep the correction image clear for the next frame. */
        memset(r->corr, 0, sizeof(float) * (size_t)r->cam.width * (size_t)r->cam.height);
        return fail(err, err_cap, "camera distortion cannot be inverted over the image");
    }
    dc_render_blur(r);
    return 0;
}

int dc_render_board(dc_renderer *r, const dc_emu_board *board, const dc_emu_pose *pose, const dc_render_params *p,
                    uint8_t *out, int32_t stride, char *err, size_t err_cap)
{
    if (r == NULL || board == NULL || pose == NULL || out == NULL)
        return fail(err, err_cap, "render_board: missing argument");
    if (stride < r->cam.width)
        return fail(err, err_cap, "render_board: stride is smaller than the width");
    if (render_lit_scene(r, board, pose, p, err, err_cap) != 0)
        return -1;
    dc_render_finish(r, p, out, stride);
    return 0;
}

int dc_render_board_float(dc_renderer *r, const dc_emu_board *board, const dc_emu_pose *pose,
                          const dc_render_params *p, float *out, char *err, size_t err_cap)
{
    if (r == NULL || board == NULL || pose == NULL || out == NULL)
        return fail(err, err_cap, "render_board_float: missing argument");
    if (render_lit_scene(r, board, pose, p, err, err_cap) != 0)
        return -1;
    dc_render_finish_float(r, out);
    return 0;
}

int dc_renderer_sample_points(dc_renderer *r, const dc_emu_pose *pose, int32_t i, int32_t j, int32_t ss,
                              double *xy)
{
    if (i < 0 || j < 0 || i >= r->cam.width || j >= r->cam.height || ss < 1 || ss > DC_RENDER_MAX_SUPERSAMPLE)
        return -1;
    dc_emu_ray_to_board h;
    if (dc_emu_ray_to_board_init(&h, pose) != 0)
        return -1;
    if (dc_emu_raymap_ensure(&r->rays, &r->cam, i, j, i + 3, j + 3) != 0)
        return -1;
    return dc_emu_pixel_samples(r, &h, i, j, ss, xy);
}
