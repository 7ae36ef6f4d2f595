#include "common/target.h"

#include "common/coded.h"

#include <string.h>

typedef struct {
    const char *s;
    size_t len;
    size_t pos;
    char *err;
    size_t err_cap;
} cursor;

static void copy_text(char *dst, size_t cap, size_t *at, const char *text)
{
    while (*text && *at + 1 < cap)
        dst[(*at)++] = *text++;
}

/* Writes "what" followed by " after 'X'" or " at end" context; always -1. */
static int fail(cursor *c, const char *what, const char *context)
{
    if (c->err_cap == 0)
        return -1;
    size_t at = 0;
    copy_text(c->err, c->err_cap, &at, what);
    if (context != NULL) {
        copy_text(c->err, c->err_cap, &at, " ");
        copy_text(c->err, c->err_cap, &at, context);
    }
    c->err[at] = '\0';
    return -1;
}

static int at_end(const cursor *c) { return c->pos >= c->len; }
static char peek(const cursor *c) { return at_end(c) ? '\0' : c->s[c->pos]; }
static int is_digit(char ch) { return ch >= '0' && ch <= '9'; }

static int parse_count(cursor *c, const char *name, const char *context, uint16_t *out)
{
    if (!is_digit(peek(c))) {
        char what[32] = "expected ";
        size_t at = strlen(what);
        copy_text(what, sizeof what, &at, name);
        what[at] = '\0';
        return fail(c, what, context);
    }
    uint32_t v = 0;
    while (is_digit(peek(c))) {
        v = v * 10 + (uint32_t)(c->s[c->pos++] - '0');
        if (v > DC_TARGET_MAX_SIDE)
            return fail(c, name, "is over the maximum of 100");
    }
    if (v < 2)
        return fail(c, name, "must be at least 2");
    *out = (uint16_t)v;
    return 0;
}

/* A length in mm with up to 3 decimals, as micrometres. */
static int parse_length_um(cursor *c, const char *name, const char *context, int32_t *out)
{
    if (!is_digit(peek(c))) {
        char what[40] = "expected ";
        size_t at = strlen(what);
        copy_text(what, sizeof what, &at, name);
        copy_text(what, sizeof what, &at, " in mm");
        what[at] = '\0';
        return fail(c, what, context);
    }
    int64_t um = 0;
    while (is_digit(peek(c))) {
        um = um * 10 + (c->s[c->pos++] - '0');
        if (um * 1000 > DC_TARGET_MAX_PITCH_UM)
            return fail(c, name, "is over the maximum of 1000 mm");
    }
    um *= 1000;
    if (peek(c) == '.') {
        c->pos++;
        int64_t scale = 100;
        if (!is_digit(peek(c)))
            return fail(c, name, "needs digits after the decimal point");
        while (is_digit(peek(c))) {
            if (scale == 0)
                return fail(c, name, "has more than 3 decimals (micrometre resolution)");
            um += (c->s[c->pos++] - '0') * scale;
            scale /= 10;
        }
    }
    /* The integer part alone may be exactly 1000 mm; decimals can still tip it over. */
    if (um > DC_TARGET_MAX_PITCH_UM)
        return fail(c, name, "is over the maximum of 1000 mm");
    if (um <= 0)
        return fail(c, name, "must be greater than 0");
    *out = (int32_t)um;
    return 0;
}

static int expect_colon(cursor *c, const char *context)
{
    if (peek(c) != ':')
        return fail(c, "expected ':'", context);
    c->pos++;
    return 0;
}

/* Names the character that stands where an option's ':' should be. */
static int fail_unexpected(cursor *c, const char *context)
{
    char what[] = "unexpected '?'";
    char ch = peek(c);
    if (ch >= ' ' && ch <= '~')
        what[12] = ch;
    return fail(c, what, context);
}

/* The option word (marker or coded) at the cursor, which must end the spec;
 * both ask for a symmetric grid and exclude each other (other: the one
 * already given). 1 when taken into *flag, 0 when the text there is not the
 * word (or the word runs on), -1 after the error. */
static int take_word_option(cursor *c, const char *word, dc_grid_kind kind, uint8_t other, uint8_t *flag)
{
    size_t n = strlen(word), left = c->len - c->pos;
    if (left < n || memcmp(c->s + c->pos, word, n) != 0 || (left > n && c->s[c->pos + n] != ':'))
        return 0;
    char quoted[12] = "'";
    size_t at = 1;
    copy_text(quoted, sizeof quoted, &at, word);
    copy_text(quoted, sizeof quoted, &at, "'");
    quoted[at] = '\0';
    if (left > n)
        return fail(c, quoted, "must be the last option");
    if (kind != DC_GRID_SYMMETRIC)
        return fail(c, quoted, "is only for symmetric 'dots:' grids");
    if (other)
        return fail(c, "'coded' and 'marker' cannot be combined", NULL);
    *flag = 1;
    c->pos += n;
    return 1;
}

int dc_target_parse(const char *spec, size_t len, dc_target *out, char *err, size_t err_cap)
{
    cursor c = {spec, len, 0, err, err_cap};
    dc_target t;
    memset(&t, 0, sizeof t);
    if (spec == NULL || out == NULL)
        return fail(&c, "no target spec given", NULL);
    if (len > DC_TARGET_SPEC_MAX)
        return fail(&c, "target spec is longer than 64 characters", NULL);
    if (len >= 5 && memcmp(spec, "dots:", 5) == 0) {
        t.kind = DC_GRID_SYMMETRIC;
        c.pos = 5;
    } else if (len >= 6 && memcmp(spec, "adots:", 6) == 0) {
        t.kind = DC_GRID_ASYMMETRIC;
        c.pos = 6;
    } else {
        return fail(&c, "expected 'dots:' or 'adots:' at the start", NULL);
    }
    if (parse_count(&c, "COLS", "after ':'", &t.cols) != 0)
        return -1;
    if (peek(&c) != 'x')
        return fail(&c, "expected 'x' after COLS", NULL);
    c.pos++;
    if (parse_count(&c, "ROWS", "after 'x'", &t.rows) != 0)
        return -1;
    if (dc_target_dot_count(&t) > DC_TARGET_MAX_DOTS)
        return fail(&c, "COLSxROWS is over the maximum of 2048 dots", NULL);
    if (expect_colon(&c, "after ROWS") != 0)
        return -1;
    if (parse_length_um(&c, "PITCH", "after ROWS", &t.pitch_um) != 0)
        return -1;
    const char *after = "after PITCH";
    while (!at_end(&c)) {
        if (peek(&c) != ':')
            return fail_unexpected(&c, after);
        c.pos++;
        if (peek(&c) == 'd') {
            if (t.diameter_um != 0)
                return fail(&c, "diameter given twice", NULL);
            c.pos++;
            if (parse_length_um(&c, "DIAMETER", "after 'd'", &t.diameter_um) != 0)
                return -1;
            after = "after DIAMETER";
            continue;
        }
        int taken = take_word_option(&c, "marker", t.kind, t.coded, &t.has_marker);
        if (taken == 0)
            taken = take_word_option(&c, "coded", t.kind, t.has_marker, &t.coded);
        if (taken < 0)
            return -1;
        if (taken == 0)
            return fail(&c, "expected 'dDIAMETER' or 'marker' or 'coded' after ':'", NULL);
    }
    if (t.diameter_um != 0 && t.diameter_um >= t.pitch_um)
        return fail(&c, "DIAMETER must be smaller than PITCH", NULL);
    if (t.coded) {
        if (t.diameter_um == 0)
            return fail(&c, "a coded board needs dDIAMETER (its big dots are 1.5x DIAMETER)", NULL);
        if (t.cols < DC_CODED_MIN_SIDE || t.rows < DC_CODED_MIN_SIDE)
            return fail(&c, "a coded board must be at least 4x4 dots", NULL);
        if (!dc_coded_size_ok(t.cols, t.rows))
            return fail(&c, "a coded board is at most 30x20 (or 20x30) dots", NULL);
        /* PITCH - 1.5 DIAMETER >= 0.3 PITCH between two big neighbours */
        if ((int64_t)t.diameter_um * 15 > (int64_t)t.pitch_um * 7)
            return fail(&c, "coded: DIAMETER must be at most 7/15 of PITCH (0.3 PITCH between big dots)", NULL);
    }
    *out = t;
    return 0;
}

int dc_target_validate(const dc_target *t)
{
    if (t == NULL || (t->kind != DC_GRID_SYMMETRIC && t->kind != DC_GRID_ASYMMETRIC))
        return -1;
    if (t->cols < 2 || t->rows < 2 || t->cols > DC_TARGET_MAX_SIDE || t->rows > DC_TARGET_MAX_SIDE)
        return -1;
    if (dc_target_dot_count(t) > DC_TARGET_MAX_DOTS)
        return -1;
    if (t->pitch_um <= 0 || t->pitch_um > DC_TARGET_MAX_PITCH_UM)
        return -1;
    if (t->diameter_um < 0 || (t->diameter_um != 0 && t->diameter_um >= t->pitch_um))
        return -1;
    if (t->has_marker > 1 || (t->has_marker && t->kind != DC_GRID_SYMMETRIC))
        return -1;
    if (t->coded > 1)
        return -1;
    if (t->coded && (t->kind != DC_GRID_SYMMETRIC || t->has_marker || t->diameter_um == 0 ||
                     !dc_coded_size_ok(t->cols, t->rows) || (int64_t)t->diameter_um * 15 > (int64_t)t->pitch_um * 7))
        return -1;
    return 0;
}

static void append_uint(char *buf, size_t *at, uint32_t v)
{
    char digits[12];
    int n = 0;
    do {
        digits[n++] = (char)('0' + v % 10);
        v /= 10;
    } while (v > 0);
    while (n > 0)
        buf[(*at)++] = digits[--n];
}

/* Appends um (micrometres, >= 0) as millimetres without trailing zeros. */
static void append_mm(char *buf, size_t *at, int32_t um)
{
    int32_t frac = um % 1000;
    append_uint(buf, at, (uint32_t)(um / 1000));
    if (frac != 0) {
        buf[(*at)++] = '.';
        int32_t scale = 100;
        while (frac != 0) {
            buf[(*at)++] = (char)('0' + frac / scale);
            frac %= scale;
            scale /= 10;
        }
    }
}

int dc_target_format(const dc_target *t, char *buf, size_t cap)
{
    char tmp[DC_TARGET_SPEC_MAX + 16];
    size_t at = 0;
    if (dc_target_validate(t) != 0)
        return -1;
    const char *prefix = t->kind == DC_GRID_ASYMMETRIC ? "adots:" : "dots:";
    copy_text(tmp, sizeof tmp, &at, prefix);
    append_uint(tmp, &at, t->cols);
    tmp[at++] = 'x';
    append_uint(tmp, &at, t->rows);
    tmp[at++] = ':';
    append_mm(tmp, &at, t->pitch_um);
    if (t->diameter_um != 0) {
        tmp[at++] = ':';
        tmp[at++] = 'd';
        append_mm(tmp, &at, t->diameter_um);
    }
    if (t->has_marker)
        copy_text(tmp, sizeof tmp, &at, ":marker");
    if (t->coded)
        copy_text(tmp, sizeof tmp, &at, ":coded");
    if (at + 1 > cap)
        return -1;
    memcpy(buf, tmp, at);
    buf[at] = '\0';
    return (int)at;
}

void dc_target_object_point(const dc_target *t, int32_t row, int32_t col, int32_t *x_um, int32_t *y_um)
{
    if (t->kind == DC_GRID_ASYMMETRIC)
        *x_um = (2 * col + (row % 2)) * t->pitch_um;
    else
        *x_um = col * t->pitch_um;
    *y_um = row * t->pitch_um;
}

int dc_target_dot_is_big(const dc_target *t, int32_t row, int32_t col)
{
    return t->coded && dc_coded_bit(t->cols, t->rows, row, col);
}

int32_t dc_target_dot_diameter_um(const dc_target *t, int32_t row, int32_t col)
{
    if (!dc_target_dot_is_big(t, row, col))
        return t->diameter_um;
    return (int32_t)(((int64_t)t->diameter_um * DC_CODED_BIG_NUM + DC_CODED_BIG_DEN / 2) / DC_CODED_BIG_DEN);
}
