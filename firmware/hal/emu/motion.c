#include "firmware/hal/emu/motion.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "firmware/hal/emu/render/splitmix.h"

#define PI 3.14159265358979323846
#define MARGIN_PX 10.0
#define OUTLINE_POINTS 16
#define MAX_TRIES 2000

static void quat_axis_angle(const double axis[3], double angle, double q[4])
{
    double s = sin(angle / 2);
    q[0] = cos(angle / 2);
    q[1] = axis[0] * s;
    q[2] = axis[1] * s;
    q[3] = axis[2] * s;
}

static void quat_mul(const double a[4], const double b[4], double out[4])
{
    double r[4] = {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                   a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                   a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                   a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
    memcpy(out, r, sizeof r);
}

static void quat_to_matrix(const double q[4], double R[9])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    double n = w * w + x * x + y * y + z * z;
    double s = n > 0 ? 2.0 / n : 0;
    R[0] = 1 - s * (y * y + z * z);
    R[1] = s * (x * y - w * z);
    R[2] = s * (x * z + w * y);
    R[3] = s * (x * y + w * z);
    R[4] = 1 - s * (x * x + z * z);
    R[5] = s * (y * z - w * x);
    R[6] = s * (x * z - w * y);
    R[7] = s * (y * z + w * x);
    R[8] = 1 - s * (x * x + y * y);
}

/* Largest normalised radius the image corners reach: beyond it a strongly
 * distorted model may fold points back into the image. */
static double field_radius(const dc_emu_camera *cam)
{
    double corners[4][2] = {{-0.5, -0.5}, {cam->width - 0.5, -0.5}, {-0.5, cam->height - 0.5},
                            {cam->width - 0.5, cam->height - 0.5}};
    double r = 0;
    for (int k = 0; k < 4; k++) {
        double x, y;
        if (dc_emu_camera_undistort(cam, corners[k][0], corners[k][1], &x, &y) < 0)
            continue;
        double rk = sqrt(x * x + y * y);
        if (rk > r)
            r = rk;
    }
    return r > 0 ? r : 1e9;
}

/* The image point of board point (x, y) under a pose, or -1 when it lies
 * behind the camera or outside the field the model holds (max_r). */
static int project_board_point(const dc_emu_camera *cam, const dc_emu_pose *pose, double max_r, double x, double y,
                               double *u, double *v)
{
    double p[3];
    for (int i = 0; i < 3; i++)
        p[i] = pose->R[3 * i] * x + pose->R[3 * i + 1] * y + pose->t[i];
    if (p[2] <= 0 || sqrt(p[0] * p[0] + p[1] * p[1]) / p[2] > max_r)
        return -1;
    return dc_emu_camera_project(cam, p, u, v) != 0 ? -1 : 0;
}

/* Whether one dot's outline projects inside the image with a margin. */
static int dot_in_view(const dc_emu_camera *cam, const dc_emu_board *b, const dc_emu_pose *pose, double max_r,
                       int32_t row, int32_t col)
{
    double cx, cy, rad = dc_emu_board_dot_radius(b, row, col);
    dc_emu_board_dot_centre(b, row, col, &cx, &cy);
    for (int k = 0; k < OUTLINE_POINTS; k++) {
        double a = 2 * PI * k / OUTLINE_POINTS, u, v;
        if (project_board_point(cam, pose, max_r, cx + rad * cos(a), cy + rad * sin(a), &u, &v) != 0 ||
            u < MARGIN_PX || v < MARGIN_PX || u > cam->width - 1 - MARGIN_PX || v > cam->height - 1 - MARGIN_PX)
            return 0;
    }
    return 1;
}

/* Whether every dot's outline projects inside the image with a margin. */
static int board_in_view(const dc_emu_camera *cam, const dc_emu_board *b, const dc_emu_pose *pose, double max_r)
{
    for (int32_t row = 0; row < b->target.rows; row++)
        for (int32_t col = 0; col < b->target.cols; col++)
            if (!dot_in_view(cam, b, pose, max_r, row, col))
                return 0;
    return 1;
}

/* A corner view shows at least this many whole dots, this many of them
 * with their centre in the corner's square (CORNER_FRAC of the shorter image
 * side, as the host's guidance counts it). */
#define CORNER_MIN_DOTS 30
#define CORNER_MIN_IN_SQUARE 3
#define CORNER_FRAC 0.15

/* Whether a pose puts the board into image corner `corner` (0 top-left, 1
 * top-right, 2 bottom-right, 3 bottom-left) as a corner view needs. */
static int board_in_corner(const dc_emu_camera *cam, const dc_emu_board *b, const dc_emu_pose *pose, double max_r,
                           int corner)
{
    double side = CORNER_FRAC * (cam->width < cam->height ? cam->width : cam->height);
    int whole = 0, in_square = 0, right = corner == 1 || corner == 2, bottom = corner >= 2;
    for (int32_t row = 0; row < b->target.rows; row++)
        for (int32_t col = 0; col < b->target.cols; col++) {
            double cx, cy, u, v;
            dc_emu_board_dot_centre(b, row, col, &cx, &cy);
            if (!dot_in_view(cam, b, pose, max_r, row, col) ||
                project_board_point(cam, pose, max_r, cx, cy, &u, &v) != 0)
                continue;
            whole++;
            int in_u = right ? u > cam->width - 0.5 - side : u < side - 0.5;
            int in_v = bottom ? v > cam->height - 0.5 - side : v < side - 0.5;
            in_square += in_u && in_v;
        }
    return whole >= CORNER_MIN_DOTS && in_square >= CORNER_MIN_IN_SQUARE;
}

/* The pose with rotation q whose board middle lies on the ray through the
 * image point (fu, fv) (fractions of the image) at depth; -1 when that point
 * does not undistort. */
static int aim_pose(const dc_emu_camera *cam, const double q[4], const double mid[2], double fu, double fv, double depth,
                    dc_emu_pose *pose)
{
    double rx, ry;
    if (dc_emu_camera_undistort(cam, -0.5 + fu * cam->width, -0.5 + fv * cam->height, &rx, &ry) < 0)
        return -1;
    quat_to_matrix(q, pose->R);
    double ray[3] = {rx, ry, 1};
    for (int i = 0; i < 3; i++)
        pose->t[i] = depth * ray[i] - (pose->R[3 * i] * mid[0] + pose->R[3 * i + 1] * mid[1]);
    return pose->t[2] > 0 ? 0 : -1;
}

/* A rotation tilted by up to tilt_deg about a random in-plane axis and
 * rolled by up to roll_deg. */
static void random_rotation(uint64_t *rng, double tilt_deg, double roll_deg, double q[4])
{
    double axis_angle = 2 * PI * dc_splitmix_uniform(rng);
    double axis[3] = {cos(axis_angle), sin(axis_angle), 0};
    double z[3] = {0, 0, 1};
    double roll = (2 * dc_splitmix_uniform(rng) - 1) * roll_deg * PI / 180;
    double qt[4], qr[4];
    quat_axis_angle(axis, tilt_deg * PI / 180, qt);
    quat_axis_angle(z, roll, qr);
    quat_mul(qt, qr, q);
}

/* corner_views poses per image corner, visiting the corners in turn: the
 * board, closer than the whole-board views, runs off the image there. */
static int place_corner_views(dc_emu_key_pose *keys, const dc_emu_scenario *s, const dc_emu_board *board,
                              const double mid[2], double max_r, uint64_t *rng, char *err, size_t err_cap)
{
    const dc_emu_camera *cam = &s->camera;
    double lo = s->corner_distance_mm[0], hi = s->corner_distance_mm[1];
    for (uint32_t k = 0; k < 4 * s->corner_views; k++) {
        int corner = (int)(k % 4), placed = 0;
        for (int attempt = 0; attempt < MAX_TRIES && !placed; attempt++) {
            double q[4];
            random_rotation(rng, 0.5 * s->tilt_deg * dc_splitmix_uniform(rng), s->roll_deg, q);
            /* the board's middle between 10 % and 40 % of the image in from the corner */
            double a = 0.1 + 0.3 * dc_splitmix_uniform(rng), b = 0.1 + 0.3 * dc_splitmix_uniform(rng);
            double fu = (corner == 1 || corner == 2) ? 1 - a : a, fv = corner >= 2 ? 1 - b : b;
            double depth = lo + (hi - lo) * dc_splitmix_uniform(rng);
            dc_emu_pose pose;
            if (aim_pose(cam, q, mid, fu, fv, depth, &pose) == 0 && board_in_corner(cam, board, &pose, max_r, corner)) {
                memcpy(keys[k].q, q, sizeof q);
                memcpy(keys[k].t, pose.t, sizeof pose.t);
                placed = 1;
            }
        }
        if (!placed) {
            snprintf(err, err_cap, "motion: cannot put %d whole dots into image corner %d for corner view %u at %.0f..%.0f mm",
                     CORNER_MIN_DOTS, corner, k, lo, hi);
            return -1;
        }
    }
    return 0;
}

int dc_emu_motion_create(dc_emu_motion *m, const dc_emu_scenario *s, const dc_emu_board *board, char *err,
                         size_t err_cap)
{
    memset(m, 0, sizeof *m);
    uint32_t corners = 4 * s->corner_views, total = s->views + corners;
    dc_emu_key_pose *whole = calloc(total, sizeof *whole);
    m->keys = calloc(total, sizeof *m->keys);
    if (m->keys == NULL || whole == NULL) {
        free(whole);
        free(m->keys);
        m->keys = NULL;
        snprintf(err, err_cap, "out of memory");
        return -1;
    }
    m->count = total;
    m->hold_frames = s->hold_frames;
    m->move_frames = s->move_frames;
    const dc_emu_camera *cam = &s->camera;
    double max_r = field_radius(cam);
    double mid[3] = {0};
    dc_emu_board_dot_centre(board, 0, 0, &mid[0], &mid[1]);
    double x1, y1;
    dc_emu_board_dot_centre(board, board->target.rows - 1, board->target.cols - 1, &x1, &y1);
    mid[0] = (mid[0] + x1) / 2;
    mid[1] = (mid[1] + y1) / 2;
    uint64_t rng = s->render.seed * 0x2545F4914F6CDD1Dull + 0x5EED;
    double lo = s->distance_mm[0], hi = s->distance_mm[1];
    for (uint32_t k = 0; k < s->views; k++) {
        /* Tilt and depth are stratified so every run has frontal and steep,
         * near and far views; depths visit the strata in a shuffled order. */
        double tilt_goal = s->tilt_deg * (k + dc_splitmix_uniform(&rng)) / s->views;
        uint32_t depth_slot = (uint32_t)(((uint64_t)k * 7919u) % s->views);
        double depth_goal = lo + (hi - lo) * (depth_slot + dc_splitmix_uniform(&rng)) / s->views;
        uint32_t cell = (k * 4u) % 9u;
        int placed = 0;
        for (int attempt = 0; attempt < MAX_TRIES && !placed; attempt++) {
            double ease = attempt / (0.5 * MAX_TRIES);
            if (ease > 1)
                ease = 1;
            double q[4];
            random_rotation(&rng, tilt_goal * (1 - 0.5 * ease), s->roll_deg, q);
            double fu = ((cell % 3) + dc_splitmix_uniform(&rng)) / 3;
            double fv = ((cell / 3) + dc_splitmix_uniform(&rng)) / 3;
            fu = 0.5 + (fu - 0.5) * (1 - ease);
            fv = 0.5 + (fv - 0.5) * (1 - ease);
            double depth = depth_goal + (hi - depth_goal) * ease * dc_splitmix_uniform(&rng);
            dc_emu_pose pose;
            if (aim_pose(cam, q, mid, fu, fv, depth, &pose) == 0 && board_in_view(cam, board, &pose, max_r)) {
                memcpy(whole[k].q, q, sizeof q);
                memcpy(whole[k].t, pose.t, sizeof pose.t);
                placed = 1;
            }
        }
        if (!placed) {
            snprintf(err, err_cap, "motion: cannot place the whole board in view for view %u at %.0f..%.0f mm", k, lo,
                     hi);
            free(whole);
            dc_emu_motion_destroy(m);
            return -1;
        }
    }
    dc_emu_key_pose *corner_keys = whole + s->views;
    if (place_corner_views(corner_keys, s, board, mid, max_r, &rng, err, err_cap) != 0) {
        free(whole);
        dc_emu_motion_destroy(m);
        return -1;
    }
    /* Corner views spread evenly among the whole-board ones, so an operator's
     * first views already reach the corners. */
    uint32_t wi = 0, ci = 0;
    for (uint32_t i = 0; i < total; i++) {
        int corner_slot = corners > 0 && (uint64_t)(i + 1) * corners / total > (uint64_t)i * corners / total;
        m->keys[i] = corner_slot ? corner_keys[ci++] : whole[wi++];
    }
    free(whole);
    return 0;
}

void dc_emu_motion_destroy(dc_emu_motion *m)
{
    free(m->keys);
    m->keys = NULL;
    m->count = 0;
}

void dc_emu_motion_pose(const dc_emu_motion *m, uint64_t f, dc_emu_pose *pose, uint32_t *view, int *still)
{
    uint64_t cycle = (uint64_t)m->hold_frames + m->move_frames;
    uint64_t seg = f / cycle, in = f % cycle;
    uint32_t k = (uint32_t)(seg % m->count);
    const dc_emu_key_pose *a = &m->keys[k];
    *view = k;
    if (in < m->hold_frames) {
        quat_to_matrix(a->q, pose->R);
        memcpy(pose->t, a->t, sizeof a->t);
        *still = 1;
        return;
    }
    /* Moving to the next pose: normalised lerp of the rotation along the
     * shorter arc, smoothstep in time like a hand that speeds up and slows. */
    const dc_emu_key_pose *b = &m->keys[(k + 1) % m->count];
    double s = (double)(in - m->hold_frames + 1) / (m->move_frames + 1);
    s = s * s * (3 - 2 * s);
    double dot = a->q[0] * b->q[0] + a->q[1] * b->q[1] + a->q[2] * b->q[2] + a->q[3] * b->q[3];
    double sign = dot < 0 ? -1 : 1, q[4];
    for (int i = 0; i < 4; i++)
        q[i] = (1 - s) * a->q[i] + s * sign * b->q[i];
    quat_to_matrix(q, pose->R);
    for (int i = 0; i < 3; i++)
        pose->t[i] = (1 - s) * a->t[i] + s * b->t[i];
    *still = 0;
}
