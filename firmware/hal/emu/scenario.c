#include "firmware/hal/emu/scenario.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "firmware/hal/emu/json.h"
#include "firmware/hal/emu/render/board.h"

typedef struct {
    char *err;
    size_t err_cap;
} ctx;

/* The longest message fail() is given: check_keys()'s unknown key with the
 * list of known ones, both cut to fit, so no message is ever cut short. */
#define SCENARIO_MSG_MAX 300

static int fail(ctx *c, const char *path, const dc_json *j, const char *fmt, const char *what)
{
    char msg[SCENARIO_MSG_MAX];
    snprintf(msg, sizeof msg, fmt, what);
    if (j != NULL)
        snprintf(c->err, c->err_cap, "%s (line %d): %s", path, j->line, msg);
    else
        snprintf(c->err, c->err_cap, "%s: %s", path, msg);
    return -1;
}

/* Rejects members outside allowed (a NULL-terminated list). */
static int check_keys(ctx *c, const char *path, const dc_json *obj, const char *const *allowed)
{
    if (obj->kind != DC_JSON_OBJECT)
        return fail(c, path, obj, "expected an object, got %s", dc_json_kind_name(obj->kind));
    for (const dc_json *m = obj->child; m; m = m->next) {
        int ok = 0;
        for (const char *const *a = allowed; *a; a++)
            ok |= strcmp(*a, m->key) == 0;
        if (!ok) {
            char list[200] = "";
            for (const char *const *a = allowed; *a; a++) {
                strncat(list, *a, sizeof list - strlen(list) - 3);
                if (a[1])
                    strncat(list, ", ", sizeof list - strlen(list) - 1);
            }
            char msg[SCENARIO_MSG_MAX];
            snprintf(msg, sizeof msg, "unknown key '%.40s' (known: %.200s)", m->key, list);
            return fail(c, path, m, "%s", msg);
        }
    }
    return 0;
}

static int get_number(ctx *c, const dc_json *obj, const char *parent, const char *key, double lo, double hi, double *out)
{
    const dc_json *j = dc_json_get(obj, key);
    if (j == NULL)
        return 0;
    char path[96];
    snprintf(path, sizeof path, "%s.%s", parent, key);
    if (j->kind != DC_JSON_NUMBER)
        return fail(c, path, j, "expected a number, got %s", dc_json_kind_name(j->kind));
    if (!(j->number >= lo && j->number <= hi)) {
        char range[80];
        snprintf(range, sizeof range, "%g is outside %g..%g", j->number, lo, hi);
        return fail(c, path, j, "%s", range);
    }
    *out = j->number;
    return 0;
}

static int get_uint(ctx *c, const dc_json *obj, const char *parent, const char *key, double lo, double hi, uint32_t *out)
{
    double v = *out;
    if (get_number(c, obj, parent, key, lo, hi, &v) != 0)
        return -1;
    if (v != floor(v)) {
        char path[96];
        snprintf(path, sizeof path, "%s.%s", parent, key);
        return fail(c, path, dc_json_get(obj, key), "%s", "expected a whole number");
    }
    *out = (uint32_t)v;
    return 0;
}

static int get_bool(ctx *c, const dc_json *obj, const char *parent, const char *key, int *out)
{
    const dc_json *j = dc_json_get(obj, key);
    if (j == NULL)
        return 0;
    if (j->kind != DC_JSON_BOOL) {
        char path[96];
        snprintf(path, sizeof path, "%s.%s", parent, key);
        return fail(c, path, j, "expected true or false, got %s", dc_json_kind_name(j->kind));
    }
    *out = j->number != 0;
    return 0;
}

/* A printable ASCII name of 1..32 characters. */
static int get_name(ctx *c, const dc_json *obj, const char *parent, const char *key, char *out, size_t cap)
{
    const dc_json *j = dc_json_get(obj, key);
    if (j == NULL)
        return 0;
    char path[96];
    snprintf(path, sizeof path, "%s%s%s", parent, *parent ? "." : "", key);
    if (j->kind != DC_JSON_STRING)
        return fail(c, path, j, "expected a string, got %s", dc_json_kind_name(j->kind));
    size_t n = strlen(j->string);
    if (n == 0 || n >= cap)
        return fail(c, path, j, "%s", "must be 1..32 characters");
    for (size_t k = 0; k < n; k++)
        if (j->string[k] < 0x20 || j->string[k] > 0x7e)
            return fail(c, path, j, "%s", "must be printable ASCII");
    memcpy(out, j->string, n + 1);
    return 0;
}

/* An optional [near, far] distance pair in mm. */
static int get_range(ctx *c, const dc_json *j, const char *section, const char *key, double out[2])
{
    const dc_json *d = dc_json_get(j, key);
    if (d == NULL)
        return 0;
    if (d->kind != DC_JSON_ARRAY || dc_json_count(d) != 2 || d->child->kind != DC_JSON_NUMBER ||
        d->child->next->kind != DC_JSON_NUMBER || !(d->child->number > 0) ||
        !(d->child->next->number >= d->child->number) || !(d->child->next->number < 1e6)) {
        char path[64];
        snprintf(path, sizeof path, "%s.%s", section, key);
        return fail(c, path, d, "%s", "expected [near, far] with 0 < near <= far < 1e6");
    }
    out[0] = d->child->number;
    out[1] = d->child->next->number;
    return 0;
}

static void set_defaults(dc_emu_scenario *s)
{
    memset(s, 0, sizeof *s);
    /* The seed paper's camera: 2.2 um pixels, f = 11.49 mm, about 0.1 %
     * barrel distortion in the corners. */
    s->camera.width = 2592;
    s->camera.height = 1944;
    s->camera.fx = 5246.25;
    s->camera.fy = 5200.63;
    s->camera.cx = 1247.889;
    s->camera.cy = 955.033;
    s->camera.dist[0] = -0.0105;
    s->camera.dist_count = 5;
    s->fps = 15.0;
    snprintf(s->sensor, sizeof s->sensor, "emu-render");
    snprintf(s->target_spec, sizeof s->target_spec, "dots:8x6:24:d9.6");
    dc_render_params_default(&s->render);
    s->views = 40;
    s->distance_mm[0] = 0; /* 0: derived from the camera and board */
    s->distance_mm[1] = 0;
    s->tilt_deg = 40.0;
    s->roll_deg = 20.0;
    s->hold_frames = 6;
    s->move_frames = 4;
    snprintf(s->serial, sizeof s->serial, "EMU-0001");
    snprintf(s->board, sizeof s->board, "emulator");
}

static int parse_camera(ctx *c, const dc_json *j, dc_emu_scenario *s)
{
    static const char *const keys[] = {"width", "height", "fx", "fy", "cx", "cy", "skew", "dist", "fps", "sensor", NULL};
    if (check_keys(c, "camera", j, keys) != 0)
        return -1;
    dc_emu_camera *cam = &s->camera;
    uint32_t w = (uint32_t)cam->width, h = (uint32_t)cam->height;
    if (get_uint(c, j, "camera", "width", 16, 8192, &w) || get_uint(c, j, "camera", "height", 16, 8192, &h))
        return -1;
    if (dc_json_get(j, "width") || dc_json_get(j, "height")) {
        /* A new sensor: focal length and principal point follow its size
         * unless given, and there is no distortion unless given. */
        cam->fx = cam->fy = 2.0 * w;
        cam->cx = (w - 1) / 2.0;
        cam->cy = (h - 1) / 2.0;
        memset(cam->dist, 0, sizeof cam->dist);
        cam->dist_count = 0;
    }
    cam->width = (int32_t)w;
    cam->height = (int32_t)h;
    if (get_number(c, j, "camera", "fx", 1, 1e6, &cam->fx))
        return -1;
    if (dc_json_get(j, "fx") && !dc_json_get(j, "fy"))
        cam->fy = cam->fx;
    if (get_number(c, j, "camera", "fy", 1, 1e6, &cam->fy) || get_number(c, j, "camera", "cx", -(double)w, 2.0 * w, &cam->cx) ||
        get_number(c, j, "camera", "cy", -(double)h, 2.0 * h, &cam->cy) ||
        get_number(c, j, "camera", "skew", -1e4, 1e4, &cam->skew) ||
        get_number(c, j, "camera", "fps", 0.1, 1000, &s->fps) ||
        get_name(c, j, "camera", "sensor", s->sensor, sizeof s->sensor))
        return -1;
    const dc_json *d = dc_json_get(j, "dist");
    if (d != NULL) {
        size_t n = dc_json_count(d);
        if (d->kind != DC_JSON_ARRAY || !(n == 0 || n == 4 || n == 5 || n == 8))
            return fail(c, "camera.dist", d, "%s", "expected an array of 0, 4, 5 or 8 numbers (k1 k2 p1 p2 [k3 [k4 k5 k6]])");
        memset(cam->dist, 0, sizeof cam->dist);
        size_t k = 0;
        for (const dc_json *e = d->child; e; e = e->next, k++) {
            if (e->kind != DC_JSON_NUMBER || !(fabs(e->number) < 1e4))
                return fail(c, "camera.dist", e, "%s", "every coefficient must be a number below 1e4 in size");
            cam->dist[k] = e->number;
        }
        cam->dist_count = (int32_t)n;
    }
    return 0;
}

static int parse_render(ctx *c, const dc_json *j, dc_emu_scenario *s)
{
    static const char *const keys[] = {"noise", "blur", "light", "seed", "supersample", "dark", "bright",
                                       "background", "texture", "light_dots", NULL};
    if (check_keys(c, "render", j, keys) != 0)
        return -1;
    dc_render_params *p = &s->render;
    uint32_t seed = (uint32_t)p->seed, ss = (uint32_t)p->supersample;
    int light_dots = p->light_dots;
    if (get_number(c, j, "render", "noise", 0, 100, &p->noise_sigma) ||
        get_number(c, j, "render", "blur", 0, 20, &p->blur_sigma) || get_number(c, j, "render", "light", 0, 1, &p->light) ||
        get_uint(c, j, "render", "seed", 0, 4294967295.0, &seed) ||
        get_uint(c, j, "render", "supersample", 1, DC_RENDER_MAX_SUPERSAMPLE, &ss) ||
        get_number(c, j, "render", "dark", 0, 255, &p->dark) || get_number(c, j, "render", "bright", 0, 255, &p->bright) ||
        get_number(c, j, "render", "background", 0, 255, &p->background) ||
        get_number(c, j, "render", "texture", 0, 255, &p->texture) ||
        get_bool(c, j, "render", "light_dots", &light_dots))
        return -1;
    p->seed = seed;
    p->supersample = (int32_t)ss;
    p->light_dots = light_dots;
    return 0;
}

static int parse_motion(ctx *c, const dc_json *j, dc_emu_scenario *s)
{
    static const char *const keys[] = {"views",       "distance_mm",  "tilt_deg",           "roll_deg",
                                       "hold_frames", "move_frames",  "corner_views",       "corner_distance_mm",
                                       NULL};
    if (check_keys(c, "motion", j, keys) != 0)
        return -1;
    if (get_uint(c, j, "motion", "views", 1, 10000, &s->views) ||
        get_number(c, j, "motion", "tilt_deg", 0, 80, &s->tilt_deg) ||
        get_number(c, j, "motion", "roll_deg", 0, 180, &s->roll_deg) ||
        get_uint(c, j, "motion", "hold_frames", 1, 100000, &s->hold_frames) ||
        get_uint(c, j, "motion", "move_frames", 0, 100000, &s->move_frames) ||
        get_uint(c, j, "motion", "corner_views", 0, 1000, &s->corner_views) ||
        get_range(c, j, "motion", "distance_mm", s->distance_mm) ||
        get_range(c, j, "motion", "corner_distance_mm", s->corner_distance_mm))
        return -1;
    if (dc_json_get(j, "corner_distance_mm") != NULL && s->corner_views == 0)
        return fail(c, "motion.corner_distance_mm", dc_json_get(j, "corner_distance_mm"), "%s",
                    "given without corner_views");
    return 0;
}

static int parse_gpio(ctx *c, const dc_json *j, dc_emu_scenario *s)
{
    static const char *const keys[] = {"write_protect", "trigger_hz", NULL};
    if (check_keys(c, "gpio", j, keys) != 0)
        return -1;
    return get_bool(c, j, "gpio", "write_protect", &s->write_protect) ||
                   get_number(c, j, "gpio", "trigger_hz", 0, 1000, &s->trigger_hz)
               ? -1
               : 0;
}

int dc_emu_scenario_parse(const char *text, dc_emu_scenario *s, char *err, size_t err_cap)
{
    ctx c = {err, err_cap};
    set_defaults(s);
    dc_json *root = NULL;
    int rc = 0;
    if (text != NULL && *text != '\0') {
        char jerr[160];
        root = dc_json_parse(text, jerr, sizeof jerr);
        if (root == NULL) {
            snprintf(err, err_cap, "not valid JSON: %s", jerr);
            return -1;
        }
        static const char *const keys[] = {"camera", "target", "render", "motion", "serial", "board", "gpio", NULL};
        const dc_json *m;
        rc = check_keys(&c, "scenario", root, keys);
        if (rc == 0 && (m = dc_json_get(root, "camera")) != NULL)
            rc = parse_camera(&c, m, s);
        if (rc == 0 && (m = dc_json_get(root, "render")) != NULL)
            rc = parse_render(&c, m, s);
        if (rc == 0 && (m = dc_json_get(root, "motion")) != NULL)
            rc = parse_motion(&c, m, s);
        if (rc == 0 && (m = dc_json_get(root, "gpio")) != NULL)
            rc = parse_gpio(&c, m, s);
        if (rc == 0)
            rc = get_name(&c, root, "", "serial", s->serial, sizeof s->serial);
        if (rc == 0)
            rc = get_name(&c, root, "", "board", s->board, sizeof s->board);
        if (rc == 0 && (m = dc_json_get(root, "target")) != NULL) {
            if (m->kind != DC_JSON_STRING || strlen(m->string) > DC_TARGET_SPEC_MAX)
                rc = fail(&c, "target", m, "%s", "expected a target spec string such as \"dots:8x6:24:d9.6\"");
            else
                snprintf(s->target_spec, sizeof s->target_spec, "%s", m->string);
        }
    }
    dc_json_free(root);
    if (rc != 0)
        return -1;
    char terr[DC_TARGET_ERR_MAX];
    if (dc_target_parse(s->target_spec, strlen(s->target_spec), &s->target, terr, sizeof terr) != 0) {
        snprintf(err, err_cap, "target: %s", terr);
        return -1;
    }
    dc_emu_board board;
    if (dc_emu_board_init(&board, &s->target) != 0) {
        snprintf(err, err_cap, "target: the dots of '%s' would overlap", s->target_spec);
        return -1;
    }
    char merr[160];
    if (dc_emu_camera_validate(&s->camera, merr, sizeof merr) != 0) {
        snprintf(err, err_cap, "camera: %s", merr);
        return -1;
    }
    if (dc_render_params_validate(&s->render, merr, sizeof merr) != 0) {
        snprintf(err, err_cap, "render: %s", merr);
        return -1;
    }
    if (s->distance_mm[0] == 0) {
        /* The board spans about 80 % of the image width at the near end and
         * 40 % at the far end. */
        double span = board.x_max - board.x_min;
        s->distance_mm[0] = s->camera.fx * span / (0.8 * s->camera.width);
        s->distance_mm[1] = 2.0 * s->distance_mm[0];
    }
    if (s->corner_views > 0 && !s->target.coded) {
        /* only a coded board is found from part of it: other corner views would never detect */
        snprintf(err, err_cap, "motion.corner_views needs a coded target ('%s' is not)", s->target_spec);
        return -1;
    }
    if (s->corner_views > 0 && s->corner_distance_mm[0] == 0) {
        /* Close enough that the board is larger than the image. */
        s->corner_distance_mm[0] = 0.3 * s->distance_mm[0];
        s->corner_distance_mm[1] = 0.5 * s->distance_mm[0];
    }
    return 0;
}

int dc_emu_scenario_load(const char *path, dc_emu_scenario *s, char *err, size_t err_cap)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        snprintf(err, err_cap, "cannot open %s", path);
        return -1;
    }
    char *text = malloc(1 << 20);
    size_t n = text ? fread(text, 1, (1 << 20) - 1, f) : 0;
    int too_big = text && !feof(f);
    fclose(f);
    if (text == NULL || too_big) {
        free(text);
        snprintf(err, err_cap, "%s: %s", path, text ? "larger than 1 MiB" : "out of memory");
        return -1;
    }
    text[n] = '\0';
    if (strlen(text) != n) {
        free(text);
        snprintf(err, err_cap, "%s: holds a NUL byte", path);
        return -1;
    }
    char inner[400];
    int rc = dc_emu_scenario_parse(text, s, inner, sizeof inner);
    free(text);
    if (rc != 0)
        snprintf(err, err_cap, "%s: %s", path, inner);
    return rc;
}
