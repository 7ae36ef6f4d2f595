#define _DEFAULT_SOURCE /* cfmakeraw-free, but B921600 and friends */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "firmware/hal/linux/linux.h"

/* ---- clock ------------------------------------------------------------------ */
static uint64_t clock_now_us(void *ctx)
{
    (void)ctx;
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

dc_clock dc_linux_clock(void)
{
    dc_clock c = {NULL, clock_now_us};
    return c;
}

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

int dc_linux_pgm_header(const uint8_t *buf, size_t len, int32_t *w, int32_t *h, size_t *data_offset)
{
    size_t pos = 2;
    int32_t maxval;
    if (len < 8 || buf[0] != 'P' || buf[1] != '5' || pgm_number(buf, len, &pos, w) || pgm_number(buf, len, &pos, h) ||
        pgm_number(buf, len, &pos, &maxval) || maxval != 255 || pos >= len)
        return -1;
    if (*w < 1 || *h < 1 || *w > 8192 || *h > 8192)
        return -1;
    *data_offset = pos + 1; /* one whitespace byte after maxval */
    return 0;
}

static int cmp_names(const void *a, const void *b) { return strcmp((const char *)a, (const char *)b); }

/* Reads the frame in file k into c->pixels; 0 or -1. */
static int read_frame(dc_linux_files_cam *c, uint32_t k, int32_t *w, int32_t *h)
{
    char path[DC_LINUX_PATH_MAX + 260];
    snprintf(path, sizeof path, "%s/%s", c->dir, c->names[k]);
    FILE *f = fopen(path, "rb");
    if (f == NULL)
        return -1;
    uint8_t head[512];
    size_t n = fread(head, 1, sizeof head, f);
    size_t off;
    int ok = dc_linux_pgm_header(head, n, w, h, &off) == 0;
    if (ok && c->pixels != NULL) {
        ok = *w == c->width && *h == c->height && fseek(f, (long)off, SEEK_SET) == 0 &&
             fread(c->pixels, 1, (size_t)*w * (size_t)*h, f) == (size_t)*w * (size_t)*h;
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
    if (read_frame(c, 0, &c->width, &c->height) != 0) {
        snprintf(err, err_cap, "%s/%s is not an 8-bit binary PGM", dir, c->names[0]);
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
    if (read_frame(c, k, &w, &h) != 0)
        return -1; /* a file of another size or gone: a failed frame */
    dc_image_init(&frame->image, c->width, c->height, c->width, c->pixels);
    frame->timestamp_us = t;
    frame->sequence = ++c->sequence;
    return 0;
}

dc_camera dc_linux_files_cam_hal(dc_linux_files_cam *c)
{
    dc_camera h = {c, files_info, files_capture};
    return h;
}

/* ---- serial link --------------------------------------------------------------- */
static speed_t baud_constant(uint32_t baud)
{
    switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    default: return 0;
    }
}

static int serial_reopen(dc_linux_serial *s)
{
    if (s->fd >= 0)
        close(s->fd);
    s->fd = open(s->path, O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (s->fd < 0)
        return -1;
    struct termios t;
    if (tcgetattr(s->fd, &t) == 0) {
        t.c_iflag &= ~(tcflag_t)(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON | IXOFF);
        t.c_oflag &= ~(tcflag_t)OPOST;
        t.c_lflag &= ~(tcflag_t)(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
        t.c_cflag &= ~(tcflag_t)(CSIZE | PARENB | CSTOPB);
        t.c_cflag |= CS8 | CLOCAL | CREAD;
        t.c_cc[VMIN] = 0;
        t.c_cc[VTIME] = 0;
        speed_t sp = baud_constant(s->baud);
        cfsetispeed(&t, sp);
        cfsetospeed(&t, sp);
        tcsetattr(s->fd, TCSANOW, &t);
    }
    return 0;
}

int dc_linux_serial_open(dc_linux_serial *s, const char *path, uint32_t baud, dc_clock clock, char *err,
                         size_t err_cap)
{
    memset(s, 0, sizeof *s);
    s->fd = -1;
    s->clock = clock;
    s->baud = baud;
    if (strlen(path) >= sizeof s->path || baud_constant(baud) == 0) {
        snprintf(err, err_cap, baud_constant(baud) ? "serial path too long" : "unsupported baud rate");
        return -1;
    }
    strcpy(s->path, path);
    if (serial_reopen(s) != 0) {
        snprintf(err, err_cap, "cannot open %s: %s", path, strerror(errno));
        return -1;
    }
    return 0;
}

/* After a hang-up, try the device again at most every 200 ms. */
static void serial_lost(dc_linux_serial *s)
{
    if (s->fd >= 0)
        close(s->fd);
    s->fd = -1;
    s->retry_at_us = s->clock.now_us(s->clock.ctx) + 200000u;
}

static int serial_ready(dc_linux_serial *s)
{
    if (s->fd >= 0)
        return 1;
    if (s->clock.now_us(s->clock.ctx) < s->retry_at_us)
        return 0;
    if (serial_reopen(s) != 0) {
        serial_lost(s);
        return 0;
    }
    return 1;
}

static int32_t serial_read(void *ctx, uint8_t *buf, size_t cap)
{
    dc_linux_serial *s = ctx;
    if (!serial_ready(s))
        return 0;
    ssize_t r = read(s->fd, buf, cap);
    if (r > 0)
        return (int32_t)r;
    if (r < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR))
        return 0;
    if (r == 0)
        return 0;
    serial_lost(s);
    return -1;
}

static int32_t serial_write(void *ctx, const uint8_t *buf, size_t len)
{
    dc_linux_serial *s = ctx;
    if (!serial_ready(s))
        return 0;
    ssize_t r = write(s->fd, buf, len);
    if (r >= 0)
        return (int32_t)r;
    if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)
        return 0;
    serial_lost(s);
    return -1;
}

static void serial_wait(void *ctx, uint32_t timeout_us, int want_write)
{
    dc_linux_serial *s = ctx;
    int ms = (int)((timeout_us + 999u) / 1000u);
    if (s->fd < 0) {
        struct timespec ts = {0, (long)ms * 1000000L};
        nanosleep(&ts, NULL);
        return;
    }
    struct pollfd p = {s->fd, (short)(POLLIN | (want_write ? POLLOUT : 0)), 0};
    int n = poll(&p, 1, ms);
    if (n > 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL))) {
        /* Hung up: reading would spin on it, so back off and reopen. */
        serial_lost(s);
        struct timespec ts = {0, 20000000L};
        nanosleep(&ts, NULL);
    }
}

dc_link dc_linux_serial_hal(dc_linux_serial *s)
{
    dc_link l = {s, serial_read, serial_write, serial_wait};
    return l;
}

/* ---- gpio --------------------------------------------------------------------------- */
static volatile sig_atomic_t trigger_count;

void dc_linux_gpio_on_sigusr1(int sig)
{
    (void)sig;
    trigger_count++;
}

static uint32_t gpio_edges(void *ctx)
{
    (void)ctx;
    return (uint32_t)trigger_count;
}

static int gpio_write_protected(void *ctx)
{
    dc_linux_gpio *g = ctx;
    if (g->write_protect_path == NULL)
        return 0;
    FILE *f = fopen(g->write_protect_path, "r");
    if (f == NULL)
        return 1; /* a line we cannot read protects the store */
    int c = fgetc(f);
    fclose(f);
    return c == '1';
}

dc_gpio dc_linux_gpio_hal(dc_linux_gpio *g)
{
    dc_gpio h = {g, gpio_edges, gpio_write_protected};
    return h;
}
