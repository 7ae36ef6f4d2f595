#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "firmware/hal/emu/emu.h"
#include "firmware/hal/emu/render/truth.h"

int dc_emu_cam_create(dc_emu_cam *c, const dc_emu_scenario *s, dc_clock clock, const char *truth_path, char *err,
                      size_t err_cap)
{
    memset(c, 0, sizeof *c);
    c->scenario = s;
    c->clock = clock;
    if (dc_emu_board_init(&c->board, &s->target) != 0) {
        snprintf(err, err_cap, "target: the board cannot be drawn");
        return -1;
    }
    if (dc_emu_motion_create(&c->motion, s, &c->board, err, err_cap) != 0)
        return -1;
    c->renderer = dc_renderer_create(&s->camera, err, err_cap);
    c->pixels = malloc((size_t)s->camera.width * (size_t)s->camera.height);
    if (c->renderer == NULL || c->pixels == NULL) {
        if (c->pixels == NULL)
            snprintf(err, err_cap, "out of memory for the frame");
        dc_emu_cam_destroy(c);
        return -1;
    }
    if (truth_path != NULL) {
        c->truth = fopen(truth_path, "w");
        c->truth_dots = malloc(sizeof(dc_dot_truth) * DC_TARGET_MAX_DOTS);
        c->truth_count = -1;
        if (c->truth == NULL || c->truth_dots == NULL) {
            snprintf(err, err_cap, "cannot write %s", truth_path);
            dc_emu_cam_destroy(c);
            return -1;
        }
    }
    return 0;
}

void dc_emu_cam_destroy(dc_emu_cam *c)
{
    dc_emu_motion_destroy(&c->motion);
    dc_renderer_destroy(c->renderer);
    free(c->pixels);
    if (c->truth)
        fclose(c->truth);
    free(c->truth_dots);
    c->truth_dots = NULL;
    c->renderer = NULL;
    c->pixels = NULL;
    c->truth = NULL;
}

int dc_emu_cam_save_frames(dc_emu_cam *c, const char *dir, char *err, size_t err_cap)
{
    if (access(dir, W_OK | X_OK) != 0) {
        snprintf(err, err_cap, "cannot write frames into %s: %s", dir, strerror(errno));
        return -1;
    }
    c->frames_dir = dir;
    return 0;
}

/* Written under a temporary name and renamed, so a reader never sees half a frame. */
static void write_frame(const dc_emu_cam *c, uint32_t frame_id)
{
    char path[4096], tmp[4200];
    int w = c->scenario->camera.width, h = c->scenario->camera.height;
    if (snprintf(path, sizeof path, "%s/%u.pgm", c->frames_dir, frame_id) >= (int)sizeof path)
        return;
    snprintf(tmp, sizeof tmp, "%s.part", path);
    FILE *f = fopen(tmp, "wb");
    if (f == NULL)
        return;
    fprintf(f, "P5\n%d %d\n255\n", w, h);
    size_t n = fwrite(c->pixels, 1, (size_t)w * (size_t)h, f);
    if (fclose(f) == 0 && n == (size_t)w * (size_t)h)
        rename(tmp, path);
    else
        unlink(tmp);
}

static void get_info(void *ctx, dc_camera_info *info)
{
    const dc_emu_cam *c = ctx;
    memset(info, 0, sizeof *info);
    info->width = c->scenario->camera.width;
    info->height = c->scenario->camera.height;
    info->max_rate_mfps = (uint32_t)(c->scenario->fps * 1000.0 + 0.5);
    snprintf(info->sensor, sizeof info->sensor, "%s", c->scenario->sensor);
}

/* One JSON line per frame: the pose and every dot's truth, so tests can
 * compare what the camera reports with what was drawn. */
static void write_truth(dc_emu_cam *c, uint32_t frame_id, uint32_t view, int still, const dc_emu_pose *pose)
{
    if (c->truth_count < 0 || memcmp(&c->truth_pose, pose, sizeof *pose) != 0) {
        c->truth_count = dc_truth_board(&c->scenario->camera, &c->board, pose, c->truth_dots, DC_TARGET_MAX_DOTS);
        c->truth_pose = *pose;
    }
    const dc_dot_truth *dots = c->truth_dots;
    int n = c->truth_count;
    fprintf(c->truth, "{\"frame_id\": %u, \"view\": %u, \"still\": %s, \"R\": [", frame_id, view,
            still ? "true" : "false");
    for (int k = 0; k < 9; k++)
        fprintf(c->truth, "%s%.17g", k ? ", " : "", pose->R[k]);
    fprintf(c->truth, "], \"t\": [%.17g, %.17g, %.17g], \"dots\": [", pose->t[0], pose->t[1], pose->t[2]);
    for (int k = 0; k < n; k++) {
        const dc_dot_truth *d = &dots[k];
        int ok = d->visible && d->u_contour == d->u_contour; /* NaN is not JSON */
        fprintf(c->truth, "%s[%d, %d, %.10g, %.10g, %.10g, %.10g, %.10g, %.10g, %d]", k ? ", " : "", (int)d->row,
                (int)d->col, ok ? d->u_contour : -1.0, ok ? d->v_contour : -1.0, ok ? d->major : 0.0,
                ok ? d->minor : 0.0, d->x_mm, d->y_mm, ok);
    }
    fprintf(c->truth, "]}\n");
    fflush(c->truth);
}

static int capture(void *ctx, dc_camera_frame *frame)
{
    dc_emu_cam *c = ctx;
    const dc_emu_scenario *s = c->scenario;
    dc_emu_pose pose;
    uint32_t view = 0;
    int still = 0;
    dc_emu_motion_pose(&c->motion, c->frames, &pose, &view, &still);
    dc_render_params p = s->render;
    /* The scene's lighting stays (seed); every frame has fresh noise. */
    p.noise_seed = (s->render.seed + c->frames * 0x9E3779B9ull) | 1u;
    uint64_t t = c->clock.now_us(c->clock.ctx);
    char err[160];
    int rc = dc_render_board(c->renderer, &c->board, &pose, &p, c->pixels, s->camera.width, err, sizeof err);
    c->frames++;
    if (rc != 0)
        return -1;
    uint32_t id = (uint32_t)c->frames;
    if (c->truth != NULL)
        write_truth(c, id, view, still, &pose);
    if (c->frames_dir != NULL)
        write_frame(c, id);
    if (dc_image_init(&frame->image, s->camera.width, s->camera.height, s->camera.width, c->pixels) != 0)
        return -1;
    frame->timestamp_us = t;
    frame->sequence = id;
    return 0;
}

dc_camera dc_emu_cam_hal(dc_emu_cam *c)
{
    dc_camera h = {c, get_info, capture, NULL};
    return h;
}
