#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "firmware/hal/linux/linux.h"

/* ---- PGM files ------------------------------------------------------------------ */
static int pgm_number(const uint8_t *buf, size_t len, size_t *pos, int32_t *out)
{
    for (;;) {
        while (*pos < len && (buf[*pos] == ' ' || buf[*pos] == '\t' || buf[*pos] == '\n' || buf[*pos] == '\r'))
            (*pos)++;
        if (*pos < len && buf[*pos] == '#') {
            while (*pos < len && buf[*pos] != '\n')
                (*pos)++;
            continue;
        }
        break;
    }
    int64_t v = 0;
    size_t start = *pos;
    while (*pos < len && buf[*pos] >= '0' && buf[*pos] <= '9' && v < 100000)
        v = v * 10 + (buf[(*pos)++] - '0');
    if (*pos == start || v >= 100000)
        return -1;
    *out = (int32_t)v;
    return 0;
}

int dc_linux_pgm_parse(const uint8_t *buf, size_t len, int32_t *w, int32_t *h, size_t *data_offset,
                       const char **why)
{
    size_t pos = 2;
    int32_t maxval;
    *why = NULL;
    if (len < 2 || buf[0] != 'P' || buf[1] != '5')
        *why = len >= 2 && buf[0] == 'P' && buf[1] == '2' ? "ASCII PGM (P2); only binary P5 is read"
                                                          : "not a binary PGM (no P5 magic)";
    else if (pgm_number(buf, len, &pos, w) || pgm_number(buf, len, &pos, h))
        *why = "width and height missing or over 99999";
    else if (*w < 1 || *h < 1 || *w > 8192 || *h > 8192)
        *why = "size outside 1..8192 px";
    else if (pgm_number(buf, len, &pos, &maxval))
        *why = "maximum grey value missing";
    else if (maxval != 255)
        *why = "not 8-bit (maximum grey value is not 255)";
    else if (pos >= len || (buf[pos] != ' ' && buf[pos] != '\n' && buf[pos] != '\r' && buf[pos] != '\t'))
        *why = "header does not end in one whitespace byte";
    if (*why != NULL)
        return -1;
    *data_offset = pos + 1;
    return 0;
}

int dc_linux_pgm_header(const uint8_t *buf, size_t len, int32_t *w, int32_t *h, size_t *data_offset)
{
    const char *why;
    return dc_linux_pgm_parse(buf, len, w, h, data_offset, &why);
}

static int cmp_names(const void *a, const void *b) { return strcmp((const char *)a, (const char *)b); }

/* Reads the frame in file k into c->pixels; 0, or -1 with *why set. */
static int read_frame(dc_linux_files_cam *c, uint32_t k, int32_t *w, int32_t *h, const char **why)
{
    char path[DC_LINUX_PATH_MAX + 260];
    snprintf(path, sizeof path, "%s/%s", c->dir, c->names[k]);
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        *why = "cannot be opened";
        return -1;
    }
    uint8_t head[512];
    size_t n = fread(head, 1, sizeof head, f);
    size_t off;
    int ok = dc_linux_pgm_parse(head, n, w, h, &off, why) == 0;
    if (ok && c->pixels != NULL) {
        ok = *w == c->width && *h == c->height;
        *why = ok ? NULL : "size differs from the first image";
    }
    size_t need = (size_t)*w * (size_t)*h;
    if (ok && (fseek(f, (long)off, SEEK_SET) != 0 ||
               (c->pixels != NULL ? fread(c->pixels, 1, need, f) != need
                                  : fseek(f, (long)(off + need - 1), SEEK_SET) != 0 || fgetc(f) == EOF))) {
        ok = 0;
        *why = "pixel data shorter than width x height";
    }
    fclose(f);
    return ok ? 0 : -1;
}

int dc_linux_files_cam_open(dc_linux_files_cam *c, const char *dir, double fps, dc_clock clock, char *err,
                            size_t err_cap)
{
    memset(c, 0, sizeof *c);
    c->clock = clock;
    if (strlen(dir) >= sizeof c->dir) {
        snprintf(err, err_cap, "image folder path too long");
        return -1;
    }
    strcpy(c->dir, dir);
    if (!(fps >= 0.1 && fps <= 1000)) {
        snprintf(err, err_cap, "frame rate must be 0.1..1000 fps");
        return -1;
    }
    c->max_rate_mfps = (uint32_t)(fps * 1000 + 0.5);
    DIR *d = opendir(dir);
    if (d == NULL) {
        snprintf(err, err_cap, "cannot open image folder %s: %s", dir, strerror(errno));
        return -1;
    }
    c->names = calloc(DC_LINUX_MAX_FILES, sizeof *c->names);
    struct dirent *e;
    while (c->names != NULL && (e = readdir(d)) != NULL && c->count < DC_LINUX_MAX_FILES) {
        size_t n = strlen(e->d_name);
        if (n > 4 && n < 255 && strcmp(e->d_name + n - 4, ".pgm") == 0)
            strcpy(c->names[c->count++], e->d_name);
    }
    closedir(d);
    if (c->names == NULL || c->count == 0) {
        snprintf(err, err_cap, "no .pgm images in %s", dir);
        dc_linux_files_cam_close(c);
        return -1;
    }
    qsort(c->names, c->count, sizeof *c->names, cmp_names);
    const char *why;
    if (read_frame(c, 0, &c->width, &c->height, &why) != 0) {
        snprintf(err, err_cap, "%s/%s: %s", dir, c->names[0], why);
        dc_linux_files_cam_close(c);
        return -1;
    }
    c->pixels = malloc((size_t)c->width * (size_t)c->height);
    if (c->pixels == NULL) {
        snprintf(err, err_cap, "out of memory");
        dc_linux_files_cam_close(c);
        return -1;
    }
    return 0;
}

void dc_linux_files_cam_close(dc_linux_files_cam *c)
{
    free(c->names);
    free(c->pixels);
    c->names = NULL;
    c->pixels = NULL;
}

static void files_info(void *ctx, dc_camera_info *info)
{
    const dc_linux_files_cam *c = ctx;
    memset(info, 0, sizeof *info);
    info->width = c->width;
    info->height = c->height;
    info->max_rate_mfps = c->max_rate_mfps;
    snprintf(info->sensor, sizeof info->sensor, "pgm-files");
}

static int files_capture(void *ctx, dc_camera_frame *frame)
{
    dc_linux_files_cam *c = ctx;
    uint64_t t = c->clock.now_us(c->clock.ctx);
    uint32_t k = c->next;
    c->next = (c->next + 1) % c->count;
    int32_t w, h;
    const char *why;
    if (read_frame(c, k, &w, &h, &why) != 0) { /* a file of another size or gone: a failed frame */
        snprintf(c->why, sizeof c->why, "image %.255s: %s", c->names[k], why);
        return -1;
    }
    dc_image_init(&frame->image, c->width, c->height, c->width, c->pixels);
    frame->timestamp_us = t;
    frame->sequence = ++c->sequence;
    return 0;
}

static const char *files_last_error(void *ctx)
{
    const dc_linux_files_cam *c = ctx;
    return c->why;
}

dc_camera dc_linux_files_cam_hal(dc_linux_files_cam *c)
{
    dc_camera h = {c, files_info, files_capture, files_last_error};
    return h;
}

