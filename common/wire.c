#include "common/wire.h"

#include <string.h>

#include "common/bytes.h"
#include "common/image.h"
#include "common/wire_codec.h"

/* ---- strings ------------------------------------------------------------ */

static dc_wire_status text_set(uint8_t *len, char *text, size_t max, const char *src)
{
    if (src == NULL)
        return DC_WIRE_E_ARG;
    size_t n = strlen(src);
    if (n > max || !dc_utf8_valid((const uint8_t *)src, n))
        return DC_WIRE_E_STRING;
    memcpy(text, src, n);
    text[n] = '\0';
    *len = (uint8_t)n;
    return DC_WIRE_OK;
}

dc_wire_status dc_wire_name_set(dc_wire_name *dst, const char *src)
{
    return dst == NULL ? DC_WIRE_E_ARG : text_set(&dst->len, dst->text, DC_WIRE_NAME_MAX, src);
}

dc_wire_status dc_wire_text_set(dc_wire_text *dst, const char *src)
{
    return dst == NULL ? DC_WIRE_E_ARG : text_set(&dst->len, dst->text, DC_WIRE_TEXT_MAX, src);
}

static dc_wire_status put_str(dc_writer *w, uint8_t len, const char *text, size_t max)
{
    if (len > max || !dc_utf8_valid((const uint8_t *)text, len))
        return DC_WIRE_E_STRING;
    dc_writer_u8(w, len);
    dc_writer_bytes(w, text, len);
    return DC_WIRE_OK;
}

static dc_wire_status get_str(dc_reader *r, uint8_t *len, char *text, size_t max)
{
    uint8_t n = dc_reader_u8(r);
    const uint8_t *p = dc_reader_take(r, n);
    if (p == NULL)
        return DC_WIRE_E_SHORT;
    if (n > max || !dc_utf8_valid(p, n))
        return DC_WIRE_E_STRING;
    memcpy(text, p, n);
    text[n] = '\0';
    *len = n;
    return DC_WIRE_OK;
}

#define PUT_NAME(w, name) put_str((w), (name).len, (name).text, DC_WIRE_NAME_MAX)
#define GET_NAME(r, name) get_str((r), &(name).len, (name).text, DC_WIRE_NAME_MAX)
#define PUT_TEXT(w, t) put_str((w), (t).len, (t).text, DC_WIRE_TEXT_MAX)
#define GET_TEXT(r, t) get_str((r), &(t).len, (t).text, DC_WIRE_TEXT_MAX)
#define TRY(expr)                                                                                            \
    do {                                                                                                     \
        dc_wire_status try_status_ = (expr);                                                                 \
        if (try_status_ != DC_WIRE_OK)                                                                       \
            return try_status_;                                                                              \
    } while (0)

static int image_size_ok(uint32_t w, uint32_t h)
{
    return w >= 1 && h >= 1 && w <= DC_IMAGE_MAX_WIDTH && h <= DC_IMAGE_MAX_HEIGHT;
}

static int type_known(uint32_t t) { return t >= DC_MSG_TYPE_FIRST && t <= DC_MSG_TYPE_LAST; }

/* ---- HELLO, INFO ---------------------------------------------------------- */

static dc_wire_status hello_encode(const dc_msg_hello *m, dc_writer *w) { return PUT_NAME(w, m->host_version); }

static dc_wire_status hello_decode(dc_msg_hello *m, dc_reader *r) { return GET_NAME(r, m->host_version); }

static dc_wire_status info_check(const dc_msg_info *m)
{
    if (m->protocol_version == 0 || !image_size_ok(m->width, m->height) || m->calib_present > 1)
        return DC_WIRE_E_RANGE;
    if (!m->calib_present && (m->calib_sequence != 0 || m->calib_crc != 0))
        return DC_WIRE_E_RANGE;
    if (m->capabilities & ~DC_INFO_CAP_ALL)
        return DC_WIRE_E_RESERVED;
    return DC_WIRE_OK;
}

static dc_wire_status info_encode(const dc_msg_info *m, dc_writer *w)
{
    TRY(info_check(m));
    TRY(PUT_NAME(w, m->serial));
    TRY(PUT_NAME(w, m->firmware_version));
    dc_writer_u8(w, m->protocol_version);
    TRY(PUT_NAME(w, m->board));
    TRY(PUT_NAME(w, m->sensor));
    dc_writer_u16(w, m->width);
    dc_writer_u16(w, m->height);
    dc_writer_u8(w, m->calib_present);
    dc_writer_u32(w, m->calib_sequence);
    dc_writer_u32(w, m->calib_crc);
    dc_writer_u32(w, m->max_rate_mfps);
    dc_writer_u32(w, m->capabilities);
    return DC_WIRE_OK;
}

static dc_wire_status info_decode(dc_msg_info *m, dc_reader *r)
{
    TRY(GET_NAME(r, m->serial));
    TRY(GET_NAME(r, m->firmware_version));
    m->protocol_version = dc_reader_u8(r);
    TRY(GET_NAME(r, m->board));
    TRY(GET_NAME(r, m->sensor));
    m->width = dc_reader_u16(r);
    m->height = dc_reader_u16(r);
    m->calib_present = dc_reader_u8(r);
    m->calib_sequence = dc_reader_u32(r);
    m->calib_crc = dc_reader_u32(r);
    m->max_rate_mfps = dc_reader_u32(r);
    m->capabilities = dc_reader_u32(r);
    if (r->overrun)
        return DC_WIRE_E_SHORT;
    return info_check(m);
}

/* ---- SET_TARGET, START_STREAM --------------------------------------------- */

static dc_wire_status set_target_encode(const dc_msg_set_target *m, dc_writer *w)
{
    dc_target parsed;
    TRY(put_str(w, m->spec_len, m->spec, DC_TARGET_SPEC_MAX));
    return dc_target_parse(m->spec, m->spec_len, &parsed, NULL, 0) == 0 ? DC_WIRE_OK : DC_WIRE_E_TARGET;
}

static dc_wire_status set_target_decode(dc_msg_set_target *m, dc_reader *r)
{
    TRY(get_str(r, &m->spec_len, m->spec, DC_TARGET_SPEC_MAX));
    return dc_target_parse(m->spec, m->spec_len, &m->target, NULL, 0) == 0 ? DC_WIRE_OK : DC_WIRE_E_TARGET;
}

static dc_wire_status stream_check(const dc_msg_start_stream *m)
{
    if (m->mode > DC_STREAM_SINGLE)
        return DC_WIRE_E_RANGE;
    if (m->flags & ~DC_STREAM_FLAG_ALL)
        return DC_WIRE_E_RESERVED;
    return DC_WIRE_OK;
}

static dc_wire_status start_stream_encode(const dc_msg_start_stream *m, dc_writer *w)
{
    TRY(stream_check(m));
    dc_writer_u8(w, m->mode);
    dc_writer_u8(w, m->flags);
    dc_writer_u16(w, 0);
    dc_writer_u32(w, m->max_rate_mfps);
    return DC_WIRE_OK;
}

static dc_wire_status start_stream_decode(dc_msg_start_stream *m, dc_reader *r)
{
    m->mode = dc_reader_u8(r);
    m->flags = dc_reader_u8(r);
    uint16_t reserved = dc_reader_u16(r);
    m->max_rate_mfps = dc_reader_u32(r);
    if (r->overrun)
        return DC_WIRE_E_SHORT;
    if (reserved != 0)
        return DC_WIRE_E_RESERVED;
    return stream_check(m);
}

/* ---- WRITE_CALIB, CALIB ------------------------------------------------- */

static dc_wire_status record_check(const dc_msg_calib *m, dc_calib *decoded, dc_calib_status *why)
{
    if (m->record == NULL)
        return DC_WIRE_E_ARG;
    dc_calib scratch;
    dc_calib_status s = dc_calib_decode(m->record, m->record_len, decoded ? decoded : &scratch);
    if (why != NULL)
        *why = s;
    return s == DC_CALIB_OK ? DC_WIRE_OK : DC_WIRE_E_CALIB;
}

static dc_wire_status calib_encode(const dc_msg_calib *m, int with_tag, dc_writer *w)
{
    TRY(record_check(m, NULL, NULL));
    if (!with_tag && m->slot > 1)
        return DC_WIRE_E_RANGE;
    if (with_tag && m->auth_tag_len > DC_WIRE_AUTH_TAG_MAX)
        return DC_WIRE_E_RANGE;
    if (!with_tag)
        dc_writer_u8(w, m->slot);
    dc_writer_u32(w, m->record_len);
    dc_writer_bytes(w, m->record, m->record_len);
    if (with_tag) {
        dc_writer_u8(w, m->auth_tag_len);
        dc_writer_bytes(w, m->auth_tag, m->auth_tag_len);
    }
    return DC_WIRE_OK;
}

static dc_wire_status calib_decode(dc_msg_calib *m, int with_tag, dc_reader *r, dc_calib_status *why)
{
    m->slot = with_tag ? 0 : dc_reader_u8(r);
    m->record_len = dc_reader_u32(r);
    if (r->overrun)
        return DC_WIRE_E_SHORT;
    if (m->record_len > DC_CALIB_MAX_SIZE)
        return DC_WIRE_E_RANGE;
    m->record = dc_reader_take(r, m->record_len);
    m->auth_tag_len = 0;
    if (with_tag) {
        m->auth_tag_len = dc_reader_u8(r);
        const uint8_t *tag = dc_reader_take(r, m->auth_tag_len);
        if (tag != NULL) {
            if (m->auth_tag_len > DC_WIRE_AUTH_TAG_MAX)
                return DC_WIRE_E_RANGE;
            memcpy(m->auth_tag, tag, m->auth_tag_len);
        }
    }
    if (r->overrun)
        return DC_WIRE_E_SHORT;
    if (m->slot > 1)
        return DC_WIRE_E_RANGE;
    return record_check(m, &m->calib, why);
}

/* ---- ACK, NAK, LOG, STATS ------------------------------------------------ */

static dc_wire_status ack_encode(const dc_msg_ack *m, dc_writer *w)
{
    if (!type_known(m->acked_type))
        return DC_WIRE_E_RANGE;
    dc_writer_u8(w, m->acked_type);
    dc_writer_u16(w, m->acked_seq);
    dc_writer_u32(w, m->value);
    return DC_WIRE_OK;
}

static dc_wire_status ack_decode(dc_msg_ack *m, dc_reader *r)
{
    m->acked_type = dc_reader_u8(r);
    m->acked_seq = dc_reader_u16(r);
    m->value = dc_reader_u32(r);
    if (r->overrun)
        return DC_WIRE_E_SHORT;
    return type_known(m->acked_type) ? DC_WIRE_OK : DC_WIRE_E_RANGE;
}

/* A NAK may answer a type this side does not know, so acked_type is free. */
static dc_wire_status nak_encode(const dc_msg_nak *m, dc_writer *w)
{
    if (m->code < 1) /* any other code round-trips: see nak_decode */
        return DC_WIRE_E_RANGE;
    dc_writer_u8(w, m->acked_type);
    dc_writer_u16(w, m->acked_seq);
    dc_writer_u16(w, m->code);
    return PUT_TEXT(w, m->text);
}

static dc_wire_status nak_decode(dc_msg_nak *m, dc_reader *r)
{
    m->acked_type = dc_reader_u8(r);
    m->acked_seq = dc_reader_u16(r);
    m->code = dc_reader_u16(r);
    TRY(GET_TEXT(r, m->text));
    /* Codes may be added without a version bump, so a receiver older than
     * its peer must still take a NAK it cannot name; only 0 is never sent. */
    return m->code >= 1 ? DC_WIRE_OK : DC_WIRE_E_RANGE;
}

static dc_wire_status log_encode(const dc_msg_log *m, dc_writer *w)
{
    if (m->level > DC_LOG_ERROR)
        return DC_WIRE_E_RANGE;
    dc_writer_u8(w, m->level);
    dc_writer_u64(w, m->uptime_ms);
    return PUT_TEXT(w, m->text);
}

static dc_wire_status log_decode(dc_msg_log *m, dc_reader *r)
{
    m->level = dc_reader_u8(r);
    m->uptime_ms = dc_reader_u64(r);
    TRY(GET_TEXT(r, m->text));
    return m->level <= DC_LOG_ERROR ? DC_WIRE_OK : DC_WIRE_E_RANGE;
}

static dc_wire_status stats_encode(const dc_msg_stats *m, dc_writer *w)
{
    if (m->detect_mean_us > m->detect_max_us)
        return DC_WIRE_E_RANGE;
    const uint32_t v[] = {m->frames,
                          m->dropped,
                          m->detect_mean_us,
                          m->detect_max_us,
                          m->rate_mfps,
                          m->link.frames,
                          m->link.cobs_errors,
                          m->link.crc_errors,
                          m->link.oversize,
                          m->link.too_short,
                          m->link.bad_version,
                          m->link.bad_length};
    for (size_t i = 0; i < 5; i++)
        dc_writer_u32(w, v[i]);
    dc_writer_u64(w, m->uptime_ms);
    for (size_t i = 5; i < sizeof v / sizeof v[0]; i++)
        dc_writer_u32(w, v[i]);
    return DC_WIRE_OK;
}

static dc_wire_status stats_decode(dc_msg_stats *m, dc_reader *r)
{
    m->frames = dc_reader_u32(r);
    m->dropped = dc_reader_u32(r);
    m->detect_mean_us = dc_reader_u32(r);
    m->detect_max_us = dc_reader_u32(r);
    m->rate_mfps = dc_reader_u32(r);
    m->uptime_ms = dc_reader_u64(r);
    m->link.frames = dc_reader_u32(r);
    m->link.cobs_errors = dc_reader_u32(r);
    m->link.crc_errors = dc_reader_u32(r);
    m->link.oversize = dc_reader_u32(r);
    m->link.too_short = dc_reader_u32(r);
    m->link.bad_version = dc_reader_u32(r);
    m->link.bad_length = dc_reader_u32(r);
    if (r->overrun)
        return DC_WIRE_E_SHORT;
    return m->detect_mean_us <= m->detect_max_us ? DC_WIRE_OK : DC_WIRE_E_RANGE;
}

/* ---- dispatch ------------------------------------------------------------ */

dc_wire_status dc_wire_encode(const dc_msg *m, uint8_t *out, size_t cap, size_t *written)
{
    if (m == NULL || out == NULL || written == NULL)
        return DC_WIRE_E_ARG;
    dc_writer w;
    dc_writer_init(&w, out, cap);
    dc_wire_status s;
    switch (m->type) {
    case DC_MSG_HELLO: s = hello_encode(&m->u.hello, &w); break;
    case DC_MSG_INFO: s = info_encode(&m->u.info, &w); break;
    case DC_MSG_SET_TARGET: s = set_target_encode(&m->u.set_target, &w); break;
    case DC_MSG_START_STREAM: s = start_stream_encode(&m->u.start_stream, &w); break;
    case DC_MSG_STOP_STREAM:
    case DC_MSG_CAPTURE:
    case DC_MSG_READ_CALIB:
    case DC_MSG_GET_STATS: s = DC_WIRE_OK; break;
    case DC_MSG_DOTS: s = dc_wire_dots_encode(&m->u.dots, &w); break;
    case DC_MSG_WRITE_CALIB: s = calib_encode(&m->u.calib, 1, &w); break;
    case DC_MSG_CALIB: s = calib_encode(&m->u.calib, 0, &w); break;
    case DC_MSG_ACK: s = ack_encode(&m->u.ack, &w); break;
    case DC_MSG_NAK: s = nak_encode(&m->u.nak, &w); break;
    case DC_MSG_LOG: s = log_encode(&m->u.log, &w); break;
    case DC_MSG_STATS: s = stats_encode(&m->u.stats, &w); break;
    case DC_MSG_PROVISION_KEY: s = dc_wire_provision_key_encode(&m->u.provision_key, &w); break;
    case DC_MSG_PREVIEW: s = dc_wire_preview_encode(&m->u.preview, &w); break;
    case DC_MSG_PREVIEW_CHUNK: s = dc_wire_preview_chunk_encode(&m->u.preview_chunk, &w); break;
    default: return DC_WIRE_E_TYPE;
    }
    if (s != DC_WIRE_OK)
        return s;
    if (w.overflow)
        return DC_WIRE_E_SPACE;
    *written = w.len;
    return DC_WIRE_OK;
}

dc_wire_status dc_wire_decode(uint8_t type, const uint8_t *payload, size_t len, dc_msg *m)
{
    if (m == NULL || (payload == NULL && len > 0))
        return DC_WIRE_E_ARG;
    if (len > DC_FRAME_MAX_PAYLOAD)
        return DC_WIRE_E_RANGE;
    dc_reader r;
    dc_reader_init(&r, payload, len);
    dc_wire_status s;
    m->type = type;
    m->calib_status = DC_CALIB_OK;
    switch (type) {
    case DC_MSG_HELLO: s = hello_decode(&m->u.hello, &r); break;
    case DC_MSG_INFO: s = info_decode(&m->u.info, &r); break;
    case DC_MSG_SET_TARGET: s = set_target_decode(&m->u.set_target, &r); break;
    case DC_MSG_START_STREAM: s = start_stream_decode(&m->u.start_stream, &r); break;
    case DC_MSG_STOP_STREAM:
    case DC_MSG_CAPTURE:
    case DC_MSG_READ_CALIB:
    case DC_MSG_GET_STATS: s = DC_WIRE_OK; break;
    case DC_MSG_DOTS: s = dc_wire_dots_decode(&m->u.dots, &r); break;
    case DC_MSG_WRITE_CALIB: s = calib_decode(&m->u.calib, 1, &r, &m->calib_status); break;
    case DC_MSG_CALIB: s = calib_decode(&m->u.calib, 0, &r, &m->calib_status); break;
    case DC_MSG_ACK: s = ack_decode(&m->u.ack, &r); break;
    case DC_MSG_NAK: s = nak_decode(&m->u.nak, &r); break;
    case DC_MSG_LOG: s = log_decode(&m->u.log, &r); break;
    case DC_MSG_STATS: s = stats_decode(&m->u.stats, &r); break;
    case DC_MSG_PROVISION_KEY: s = dc_wire_provision_key_decode(&m->u.provision_key, &r); break;
    case DC_MSG_PREVIEW: s = dc_wire_preview_decode(&m->u.preview, &r); break;
    case DC_MSG_PREVIEW_CHUNK: s = dc_wire_preview_chunk_decode(&m->u.preview_chunk, &r); break;
    default: return DC_WIRE_E_TYPE;
    }
    if (s != DC_WIRE_OK)
        return s;
    if (r.overrun)
        return DC_WIRE_E_SHORT;
    return dc_reader_left(&r) == 0 ? DC_WIRE_OK : DC_WIRE_E_TRAILING;
}

size_t dc_wire_max_payload(uint8_t type)
{
    switch (type) {
    case DC_MSG_HELLO: return 1 + DC_WIRE_NAME_MAX;
    case DC_MSG_INFO: return 4 * (1 + DC_WIRE_NAME_MAX) + 1 + 4 + 1 + 16;
    case DC_MSG_SET_TARGET: return 1 + DC_TARGET_SPEC_MAX;
    case DC_MSG_START_STREAM: return 8;
    case DC_MSG_STOP_STREAM:
    case DC_MSG_CAPTURE:
    case DC_MSG_READ_CALIB:
    case DC_MSG_GET_STATS: return 0;
    case DC_MSG_DOTS: return DC_DOTS_FIXED_SIZE + (size_t)DC_TARGET_MAX_DOTS * DC_DOT_MEASURED_SIZE;
    case DC_MSG_WRITE_CALIB: return 4 + DC_CALIB_MAX_SIZE + 1 + DC_WIRE_AUTH_TAG_MAX;
    case DC_MSG_CALIB: return 1 + 4 + DC_CALIB_MAX_SIZE;
    case DC_MSG_ACK: return 7;
    case DC_MSG_NAK: return 5 + 1 + DC_WIRE_TEXT_MAX;
    case DC_MSG_LOG: return 9 + 1 + DC_WIRE_TEXT_MAX;
    case DC_MSG_STATS: return 56;
    case DC_MSG_PROVISION_KEY: return 1 + DC_WIRE_KEY_MAX + 1 + DC_WIRE_AUTH_TAG_MAX;
    case DC_MSG_PREVIEW: return DC_PREVIEW_SIZE;
    case DC_MSG_PREVIEW_CHUNK: return DC_PREVIEW_CHUNK_FIXED_SIZE + DC_PREVIEW_MAX_CHUNK;
    default: return 0;
    }
}

const char *dc_wire_type_name(uint8_t type)
{
    static const char *const names[] = {NULL,         "HELLO",       "INFO",        "SET_TARGET",
                                        "START_STREAM", "STOP_STREAM", "CAPTURE",     "DOTS",
                                        "WRITE_CALIB",  "READ_CALIB",  "CALIB",       "ACK",
                                        "NAK",          "LOG",         "GET_STATS",   "STATS",
                                        "PROVISION_KEY", "PREVIEW",    "PREVIEW_CHUNK"};
    return type_known(type) ? names[type] : NULL;
}

const char *dc_wire_status_text(dc_wire_status s)
{
    switch (s) {
    case DC_WIRE_OK: return "ok";
    case DC_WIRE_E_ARG: return "missing argument";
    case DC_WIRE_E_TYPE: return "unknown message type";
    case DC_WIRE_E_SPACE: return "output buffer too small";
    case DC_WIRE_E_SHORT: return "payload ends inside a field";
    case DC_WIRE_E_TRAILING: return "bytes after the last field";
    case DC_WIRE_E_STRING: return "string too long, not UTF-8 or holding NUL";
    case DC_WIRE_E_RANGE: return "field out of range";
    case DC_WIRE_E_RESERVED: return "reserved field or flag set";
    case DC_WIRE_E_TARGET: return "invalid target spec";
    case DC_WIRE_E_COUNT: return "too many dots";
    case DC_WIRE_E_CALIB: return "invalid calibration record";
    }
    return "unknown wire error";
}

const char *dc_nak_code_name(uint16_t code)
{
    static const char *const names[] = {NULL,           "BAD_FRAME",      "UNKNOWN_TYPE",   "BAD_TARGET",
                                        "BAD_STATE",    "NO_TARGET",      "NO_CALIB",       "CALIB_INVALID",
                                        "CALIB_MISMATCH", "STORE_FAILED", "AUTH_FAILED",    "BUSY",
                                        "INTERNAL",       "WRITE_PROTECTED", "BAD_PREVIEW"};
    return code >= 1 && code <= DC_NAK_CODE_MAX ? names[code] : NULL;
}
