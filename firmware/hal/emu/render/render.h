/* Ground-truth renderer of a dot board seen by a dc_emu_camera.
 *
 * A pixel's value is the integral of the scene over its square footprint
 * (pixel (i, j) covers [i - 0.5, i + 0.5] x [j - 0.5, j + 0.5]). Sample
 * points are mapped from the image to the board plane exactly: rays at pixel
 * corners come from Newton inversion of the distortion (cached per camera,
 * see raymap.h), rays inside a pixel from cubic interpolation of those and a
 * biquadratic patch on the board (error far below 1e-4 px, tested). Only
 * pixels whose footprint may cross a dot or board edge (a conservative test)
 * are supersampled; the others are exactly 0 or 1. Then, in this order:
 * Gaussian optics blur in the physical order (the irradiance is blurred, then
 * each pixel integrates its area: the pixel sees the scene through the box
 * convolved with G_sigma; supersampled pixels add their own cells' share, see
 * render_internal.h), a smooth multiplicative illumination field, additive
 * Gaussian noise, rounding and clipping to uint8.
 *
 * Pixels whose footprint reaches the board plane's horizon (ray parallel to
 * or away from the plane) show the background.
 */
#ifndef DC_EMU_RENDER_H
#define DC_EMU_RENDER_H

#include <stddef.h>
#include <stdint.h>

#include "firmware/hal/emu/render/board.h"
#include "firmware/hal/emu/render/camera_model.h"

#define DC_RENDER_MAX_SUPERSAMPLE 32

typedef struct {
    int32_t supersample; /* samples per pixel side, 1..32 */
    double dark;         /* grey level of the dots (of the board with light_dots) */
    double bright;       /* grey level of the board (of the dots with light_dots) */
    int32_t light_dots;  /* 1: bright dots on a dark board */
    double background;   /* grey level around the board */
    double texture;      /* amplitude of the background's smooth texture, grey levels */
    double light;        /* 0..1 strength of the uneven illumination (gradient + vignetting) */
    double blur_sigma;   /* Gaussian blur, px; 0 = none */
    double noise_sigma;  /* additive Gaussian noise, grey levels; 0 = none */
    uint64_t seed;       /* noise, light direction and texture are functions of the seed */
    uint64_t noise_seed; /* when not 0, the noise's seed instead: a camera's frames share one
                          * scene lighting (seed) and differ in noise only */
} dc_render_params;

/* supersample 8, dots 40 on board 210, background 90, no texture, light 0.3,
 * blur 0.8 px, noise 2.0, seed 1, noise_seed 0. */
void dc_render_params_default(dc_render_params *p);
int dc_render_params_validate(const dc_render_params *p, char *err, size_t err_cap);

typedef struct dc_renderer dc_renderer;

/* Everything that depends on the camera only is computed here and reused by
 * every frame; returns NULL with a message on bad input, a distortion that
 * folds over inside the image, or no memory. A renderer holds per-frame
 * scratch: use it from one thread at a time. */
dc_renderer *dc_renderer_create(const dc_emu_camera *cam, char *err, size_t err_cap);
void dc_renderer_destroy(dc_renderer *r);
const dc_emu_camera *dc_renderer_camera(const dc_renderer *r);

/* Renders into out (height rows of stride >= width bytes). Returns 0 or -1
 * with a message. */
int dc_render_board(dc_renderer *r, const dc_emu_board *board, const dc_emu_pose *pose, const dc_render_params *p,
                    uint8_t *out, int32_t stride, char *err, size_t err_cap);

/* The same image before noise and rounding: width x height floats, grey
 * levels (the noise-free expectation of render_board's pixels, for
 * information-limit computations). */
int dc_render_board_float(dc_renderer *r, const dc_emu_board *board, const dc_emu_pose *pose,
                          const dc_render_params *p, float *out, char *err, size_t err_cap);

/* The last frame's radiance after the blur but before light and noise
 * (width x height floats, grey levels; without blur, the pixel-integrated
 * scene) and how many pixels were supersampled. */
const float *dc_renderer_scene(const dc_renderer *r);
int64_t dc_renderer_supersampled(const dc_renderer *r);

/* For accuracy tests: the board points (x, y interleaved, mm) of the ss x ss
 * sample positions of pixel (i, j), computed as the renderer does. Sample
 * (a, b) sits at (i - 0.5 + (a + 0.5) / ss, j - 0.5 + (b + 0.5) / ss).
 * Returns 0, or -1 outside the image or where the board is not hit. */
int dc_renderer_sample_points(dc_renderer *r, const dc_emu_pose *pose, int32_t i, int32_t j, int32_t ss,
                              double *xy);

#endif
