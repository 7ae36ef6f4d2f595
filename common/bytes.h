/* Little-endian serialisation helpers for the wire protocol and the
 * calibration record. Every field is written byte by byte, so the format is
 * the same on any host whatever its endianness or struct padding.
 *
 * dc_writer and dc_reader are bounds-checked cursors with a sticky error
 * flag: after the first overrun every later put/get does nothing (gets
 * return 0), so a codec can write a run of fields and check once. */
#ifndef DC_COMMON_BYTES_H
#define DC_COMMON_BYTES_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

static inline void dc_put_u16le(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static inline void dc_put_u32le(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static inline void dc_put_u64le(uint8_t *p, uint64_t v)
{
    dc_put_u32le(p, (uint32_t)v);
    dc_put_u32le(p + 4, (uint32_t)(v >> 32));
}

static inline uint16_t dc_get_u16le(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static inline uint32_t dc_get_u32le(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static inline uint64_t dc_get_u64le(const uint8_t *p)
{
    return (uint64_t)dc_get_u32le(p) | ((uint64_t)dc_get_u32le(p + 4) << 32);
}

typedef struct {
    uint8_t *data;
    size_t cap;
    size_t len;
    int overflow; /* set once a put did not fit */
} dc_writer;

static inline void dc_writer_init(dc_writer *w, uint8_t *data, size_t cap)
{
    w->data = data;
    w->cap = data == NULL ? 0 : cap;
    w->len = 0;
    w->overflow = 0;
}

/* Reserves n bytes and returns where to write them, or NULL on overflow. */
static inline uint8_t *dc_writer_take(dc_writer *w, size_t n)
{
    if (w->overflow || n > w->cap - w->len) {
        w->overflow = 1;
        return NULL;
    }
    uint8_t *p = w->data + w->len;
    w->len += n;
    return p;
}

static inline void dc_writer_u8(dc_writer *w, uint8_t v)
{
    uint8_t *p = dc_writer_take(w, 1);
    if (p)
        p[0] = v;
}

static inline void dc_writer_u16(dc_writer *w, uint16_t v)
{
    uint8_t *p = dc_writer_take(w, 2);
    if (p)
        dc_put_u16le(p, v);
}

static inline void dc_writer_u32(dc_writer *w, uint32_t v)
{
    uint8_t *p = dc_writer_take(w, 4);
    if (p)
        dc_put_u32le(p, v);
}

static inline void dc_writer_u64(dc_writer *w, uint64_t v)
{
    uint8_t *p = dc_writer_take(w, 8);
    if (p)
        dc_put_u64le(p, v);
}

static inline void dc_writer_bytes(dc_writer *w, const void *src, size_t n)
{
    uint8_t *p = dc_writer_take(w, n);
    if (p && n > 0)
        memcpy(p, src, n);
}

typedef struct {
    const uint8_t *data;
    size_t len;
    size_t pos;
    int overrun; /* set once a get asked for more than was left */
} dc_reader;

static inline void dc_reader_init(dc_reader *r, const uint8_t *data, size_t len)
{
    r->data = data;
    r->len = data == NULL ? 0 : len;
    r->pos = 0;
    r->overrun = 0;
}

static inline size_t dc_reader_left(const dc_reader *r) { return r->overrun ? 0 : r->len - r->pos; }

/* Returns the next n bytes and steps over them, or NULL on overrun. */
static inline const uint8_t *dc_reader_take(dc_reader *r, size_t n)
{
    if (r->overrun || n > r->len - r->pos) {
        r->overrun = 1;
        return NULL;
    }
    const uint8_t *p = r->data + r->pos;
    r->pos += n;
    return p;
}

static inline uint8_t dc_reader_u8(dc_reader *r)
{
    const uint8_t *p = dc_reader_take(r, 1);
    return p ? p[0] : 0;
}

static inline uint16_t dc_reader_u16(dc_reader *r)
{
    const uint8_t *p = dc_reader_take(r, 2);
    return p ? dc_get_u16le(p) : 0;
}

static inline uint32_t dc_reader_u32(dc_reader *r)
{
    const uint8_t *p = dc_reader_take(r, 4);
    return p ? dc_get_u32le(p) : 0;
}

static inline uint64_t dc_reader_u64(dc_reader *r)
{
    const uint8_t *p = dc_reader_take(r, 8);
    return p ? dc_get_u64le(p) : 0;
}

/* 1 when s[0..n) is well-formed UTF-8 (no overlongs, no surrogates, at
 * most U+10FFFF) and contains no NUL, which the protocol's text fields
 * forbid so that C code can hold them as strings. */
static inline int dc_utf8_valid(const uint8_t *s, size_t n)
{
    size_t i = 0;
    while (i < n) {
        uint8_t b = s[i];
        size_t extra;
        uint32_t cp;
        if (b == 0)
            return 0;
        if (b < 0x80) {
            i++;
            continue;
        } else if (b >= 0xC2 && b <= 0xDF) {
            extra = 1;
            cp = b & 0x1Fu;
        } else if (b >= 0xE0 && b <= 0xEF) {
            extra = 2;
            cp = b & 0x0Fu;
        } else if (b >= 0xF0 && b <= 0xF4) {
            extra = 3;
            cp = b & 0x07u;
        } else {
            return 0;
        }
        if (extra > n - i - 1)
            return 0;
        for (size_t k = 1; k <= extra; k++) {
            if ((s[i + k] & 0xC0u) != 0x80u)
                return 0;
            cp = (cp << 6) | (s[i + k] & 0x3Fu);
        }
        if ((extra == 2 && cp < 0x800) || (extra == 3 && cp < 0x10000) || cp > 0x10FFFF ||
            (cp >= 0xD800 && cp <= 0xDFFF))
            return 0;
        i += extra + 1;
    }
    return 1;
}

#endif
