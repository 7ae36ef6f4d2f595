#include <errno.h>
#include <stdio.h>
#include <string.h>

#include "firmware/hal/linux/board_conf.h"

#define BOARD_FILE_MAX 16384

static void conf_defaults(dc_board_conf *c)
{
    memset(c, 0, sizeof *c);
    strcpy(c->name, "linux");
    strcpy(c->serial, "auto");
    c->camera = DC_BOARD_CAMERA_LIBCAMERA;
    c->width = 1920;
    c->height = 1080;
    c->fps_milli = 30000;
    strcpy(c->serial_device, "/dev/ttyGS0");
    c->baud = 921600;
    c->debounce_us = 2000;
    strcpy(c->store, "/var/lib/dotcamd/store");
}

/* A decimal with up to three fraction digits, as thousandths, in [lo, hi]. */
static int parse_milli(const char *v, uint32_t lo, uint32_t hi, uint32_t *out)
{
    uint64_t whole = 0, frac = 0;
    int digits = 0, frac_digits = 0;
    const char *p = v;
    for (; *p >= '0' && *p <= '9'; p++, digits++) {
        whole = whole * 10 + (uint64_t)(*p - '0');
        if (whole > 10000000)
            return -1;
    }
    if (*p == '.') {
        for (p++; *p >= '0' && *p <= '9'; p++, frac_digits++) {
            if (frac_digits >= 3)
                return -1;
            frac = frac * 10 + (uint64_t)(*p - '0');
        }
        if (frac_digits == 0)
            return -1;
    }
    if (*p != '\0' || digits == 0)
        return -1;
    for (int k = frac_digits; k < 3; k++)
        frac *= 10;
    uint64_t m = whole * 1000 + frac;
    if (m < lo || m > hi)
        return -1;
    *out = (uint32_t)m;
    return 0;
}

static int parse_uint(const char *v, uint32_t lo, uint32_t hi, uint32_t *out)
{
    uint32_t m;
    if (strchr(v, '.') != NULL || parse_milli(v, 0, 0xFFFFFFFFu, &m) != 0 || m % 1000 != 0)
        return -1;
    m /= 1000;
    if (m < lo || m > hi)
        return -1;
    *out = m;
    return 0;
}

static int copy_str(char *dst, size_t cap, const char *v) /* cap includes the NUL */
{
    size_t n = strlen(v);
    if (n >= cap)
        return -1;
    memcpy(dst, v, n + 1);
    return 0;
}

/* Applies one key; returns NULL or what is wrong with the value. */
static const char *conf_apply(dc_board_conf *c, const char *key, const char *v, int *known)
{
    uint32_t u;
    *known = 1;
#define STR(k, field, why)                                                                                     \
    if (strcmp(key, k) == 0)                                                                                   \
        return copy_str(c->field, sizeof c->field, v) ? why : NULL;
    STR("name", name, "at most 32 characters")
    STR("serial", serial, "at most 32 characters")
    STR("camera_id", camera_id, "too long")
    STR("images", images, "path too long")
    STR("serial_device", serial_device, "path too long")
    STR("gpio_chip", gpio_chip, "too long")
    STR("trigger_line", trigger_line, "too long")
    STR("strobe_line", strobe_line, "too long")
    STR("write_protect_line", write_protect_line, "too long")
    STR("store", store, "path too long")
#undef STR
    if (strcmp(key, "camera") == 0) {
        if (strcmp(v, "libcamera") == 0)
            c->camera = DC_BOARD_CAMERA_LIBCAMERA;
        else if (strcmp(v, "files") == 0)
            c->camera = DC_BOARD_CAMERA_FILES;
        else
            return "must be 'libcamera' or 'files'";
        return NULL;
    }
    if (strcmp(key, "width") == 0 || strcmp(key, "height") == 0) {
        if (parse_uint(v, 16, 8192, &u) != 0)
            return "must be a whole number of pixels, 16..8192";
        *(key[0] == 'w' ? &c->width : &c->height) = (int32_t)u;
        return NULL;
    }
#define NUM(k, parse, lo, hi, field, why)                                                                      \
    if (strcmp(key, k) == 0)                                                                                   \
        return parse(v, lo, hi, &c->field) ? why : NULL;
    NUM("fps", parse_milli, 100, 1000000, fps_milli, "must be 0.1..1000 frames per second")
    NUM("exposure_us", parse_uint, 0, 10000000, exposure_us, "must be 0 (auto) or 1..10000000 us")
    NUM("gain", parse_milli, 0, 64000, gain_milli, "must be 0 (auto) or 1.0..64.0")
    NUM("baud", parse_uint, 50, 12000000, baud, "must be a whole number, 50..12000000")
    NUM("debounce_us", parse_uint, 0, 1000000, debounce_us, "must be 0..1000000 us")
    NUM("pixel_um", parse_milli, 1, 100000, pixel_nm, "must be a pitch in um, e.g. 1.55")
#undef NUM
    if (strcmp(key, "write_protect_active_low") == 0) {
        if (strcmp(v, "0") != 0 && strcmp(v, "1") != 0)
            return "must be 0 or 1";
        c->write_protect_active_low = v[0] == '1';
        return NULL;
    }
    if (strcmp(key, "write_protect_bias") == 0) {
        static const char *const names[4] = {"as-is", "disabled", "pull-up", "pull-down"};
        for (int k = 0; k < 4; k++)
            if (strcmp(v, names[k]) == 0) {
                c->write_protect_bias = (dc_board_bias)k;
                return NULL;
            }
        return "must be as-is, pull-up, pull-down or disabled";
    }
    *known = 0;
    return "unknown key";
}

static char *trim(char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    size_t n = strlen(s);
    while (n > 0 && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r'))
        s[--n] = '\0';
    return s;
}

int dc_board_conf_parse(dc_board_conf *conf, const char *text, size_t len, const char *name, char *err,
                        size_t err_cap)
{
    conf_defaults(conf);
    char line[512];
    size_t pos = 0;
    for (int number = 1; pos < len; number++) {
        size_t end = pos;
        while (end < len && text[end] != '\n')
            end++;
        if (end - pos >= sizeof line) {
            snprintf(err, err_cap, "%s:%d: line longer than %zu characters", name, number, sizeof line - 1);
            return -1;
        }
        if (memchr(text + pos, '\0', end - pos) != NULL) {
            snprintf(err, err_cap, "%s:%d: NUL byte (not a text file)", name, number);
            return -1;
        }
        memcpy(line, text + pos, end - pos);
        line[end - pos] = '\0';
        pos = end + 1;
        char *hash = strchr(line, '#');
        if (hash != NULL)
            *hash = '\0';
        char *s = trim(line);
        if (*s == '\0')
            continue;
        char *eq = strchr(s, '=');
        if (eq == NULL) {
            snprintf(err, err_cap, "%s:%d: expected 'key = value', got '%.60s'", name, number, s);
            return -1;
        }
        *eq = '\0';
        char *key = trim(s), *value = trim(eq + 1);
        int known;
        const char *why = conf_apply(conf, key, value, &known);
        if (why != NULL) {
            if (known)
                snprintf(err, err_cap, "%s:%d: key '%s': %s (got '%.60s')", name, number, key, why, value);
            else
                snprintf(err, err_cap, "%s:%d: unknown key '%.40s'", name, number, key);
            return -1;
        }
    }
    if (conf->camera == DC_BOARD_CAMERA_FILES && conf->images[0] == '\0') {
        snprintf(err, err_cap, "%s: camera = files needs an 'images' folder", name);
        return -1;
    }
    if (conf->serial_device[0] == '\0' || conf->store[0] == '\0' || conf->serial[0] == '\0') {
        snprintf(err, err_cap, "%s: 'serial_device', 'store' and 'serial' must not be empty", name);
        return -1;
    }
    if (conf->gpio_chip[0] == '\0' &&
        (conf->trigger_line[0] || conf->strobe_line[0] || conf->write_protect_line[0])) {
        snprintf(err, err_cap, "%s: GPIO lines are named but 'gpio_chip' is not set", name);
        return -1;
    }
    return 0;
}

int dc_board_conf_load(dc_board_conf *conf, const char *path, char *err, size_t err_cap)
{
    static char text[BOARD_FILE_MAX];
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        conf_defaults(conf);
        snprintf(err, err_cap, "cannot open board file %s: %s", path, strerror(errno));
        return -1;
    }
    size_t n = fread(text, 1, sizeof text, f);
    int too_big = n == sizeof text;
    fclose(f);
    if (too_big) {
        conf_defaults(conf);
        snprintf(err, err_cap, "%s: larger than %d bytes", path, BOARD_FILE_MAX - 1);
        return -1;
    }
    return dc_board_conf_parse(conf, text, n, path, err, err_cap);
}
