/* Messages of the dotcal wire protocol: one payload encoder and decoder per
 * message type, over the frames of common/frame.h. Layouts, limits and the
 * version rules: common/PROTOCOL.md. All integers little-endian. */
#ifndef DC_COMMON_WIRE_H
#define DC_COMMON_WIRE_H

#include <stddef.h>
#include <stdint.h>

#include "common/calib.h"
#include "common/fixed.h"
#include "common/frame.h"
#include "common/target.h"

typedef enum {
    DC_MSG_HELLO = 0x01,        /* host -> camera */
    DC_MSG_INFO = 0x02,         /* camera -> host, answers HELLO */
    DC_MSG_SET_TARGET = 0x03,   /* host -> camera */
    DC_MSG_START_STREAM = 0x04, /* host -> camera */
    DC_MSG_STOP_STREAM = 0x05,  /* host -> camera */
    DC_MSG_CAPTURE = 0x06,      /* host -> camera: one frame now */
    DC_MSG_DOTS = 0x07,         /* camera -> host: one frame's detection */
    DC_MSG_WRITE_CALIB = 0x08,  /* host -> camera */
    DC_MSG_READ_CALIB = 0x09,   /* host -> camera */
    DC_MSG_CALIB = 0x0A,        /* camera -> host, answers READ_CALIB */
    DC_MSG_ACK = 0x0B,          /* either way */
    DC_MSG_NAK = 0x0C,          /* either way */
    DC_MSG_LOG = 0x0D,          /* camera -> host */
    DC_MSG_GET_STATS = 0x0E,    /* host -> camera */
    DC_MSG_STATS = 0x0F,        /* camera -> host, answers GET_STATS */
    DC_MSG_PROVISION_KEY = 0x10, /* host -> camera: set the station key */
    DC_MSG_PREVIEW = 0x11,       /* host -> camera: ask for downscaled frames, or stop them */
    DC_MSG_PREVIEW_CHUNK = 0x12, /* camera -> host: a piece of one downscaled frame */
} dc_msg_type;

#define DC_MSG_TYPE_FIRST DC_MSG_HELLO
#define DC_MSG_TYPE_LAST DC_MSG_PREVIEW_CHUNK

typedef enum {
    DC_WIRE_OK = 0,
    DC_WIRE_E_ARG = -1,      /* NULL pointer or unusable argument */
    DC_WIRE_E_TYPE = -2,     /* unknown message type */
    DC_WIRE_E_SPACE = -3,    /* encode: output buffer too small */
    DC_WIRE_E_SHORT = -4,    /* payload ends inside a field */
    DC_WIRE_E_TRAILING = -5, /* bytes left after the last field */
    DC_WIRE_E_STRING = -6,   /* string over its limit, not UTF-8, or holds NUL */
    DC_WIRE_E_RANGE = -7,    /* a field outside its documented range */
    DC_WIRE_E_RESERVED = -8, /* a reserved field or flag bit is set */
    DC_WIRE_E_TARGET = -9,   /* SET_TARGET spec rejected by dc_target_parse */
    DC_WIRE_E_COUNT = -10,   /* dot count over the limit or the caller's array */
    DC_WIRE_E_CALIB = -11,   /* embedded calibration record invalid (see calib_status) */
} dc_wire_status;

/* Text limits in bytes (UTF-8, no NUL); each string is u8 length + bytes. */
#define DC_WIRE_NAME_MAX 32
#define DC_WIRE_TEXT_MAX 255
#define DC_WIRE_AUTH_TAG_MAX 64
/* Station key bytes (HMAC-SHA-256 key), PROTOCOL.md "Station key". */
#define DC_WIRE_KEY_MIN 16
#define DC_WIRE_KEY_MAX 64

typedef struct {
    uint8_t len;
    char text[DC_WIRE_NAME_MAX + 1];
} dc_wire_name;

typedef struct {
    uint8_t len;
    char text[DC_WIRE_TEXT_MAX + 1];
} dc_wire_text;

typedef struct {
    dc_wire_name host_version;
} dc_msg_hello;

#define DC_INFO_CAP_TRIGGER 0x01u /* has a hardware trigger input */
#define DC_INFO_CAP_MEASURE 0x02u /* can report millimetres on the work plane */
#define DC_INFO_CAP_STATION_KEY 0x04u /* a station key is provisioned: WRITE_CALIB needs its tag */
#define DC_INFO_CAP_ALL 0x07u

typedef struct {
    dc_wire_name serial;
    dc_wire_name firmware_version;
    uint8_t protocol_version;
    dc_wire_name board;
    dc_wire_name sensor;
    uint16_t width, height;
    uint8_t calib_present;    /* 0 or 1 */
    uint32_t calib_sequence;  /* 0 when none */
    uint32_t calib_crc;       /* the record's CRC-32C, 0 when none */
    uint32_t max_rate_mfps;   /* sensor's top frame rate, milli-fps */
    uint32_t capabilities;    /* DC_INFO_CAP_* */
} dc_msg_info;

typedef struct {
    uint8_t spec_len;
    char spec[DC_TARGET_SPEC_MAX + 1]; /* e.g. "dots:8x6:24:d9.6" */
    dc_target target;                  /* decode: the parsed spec; encode: ignored */
} dc_msg_set_target;

typedef enum {
    DC_STREAM_FREE_RUN = 0, /* detect every frame, at most max_rate_mfps */
    DC_STREAM_TRIGGER = 1,  /* one detection per hardware trigger edge */
    DC_STREAM_SINGLE = 2,   /* one detection per CAPTURE */
} dc_stream_mode;

#define DC_STREAM_FLAG_MEASURE 0x01u /* add work-plane X, Y, radius to DOTS */
#define DC_STREAM_FLAG_PARTIAL 0x02u /* report partial grids */
#define DC_STREAM_FLAG_ALL 0x03u

typedef struct {
    uint8_t mode;           /* dc_stream_mode */
    uint8_t flags;          /* DC_STREAM_FLAG_* */
    uint32_t max_rate_mfps; /* 0: as fast as the camera goes */
} dc_msg_start_stream;

/* Status and reason values are those of firmware/vision/detect.h. */
#define DC_WIRE_STATUS_MAX 2
#define DC_WIRE_REASON_MAX 8
#define DC_DOTS_FLAG_MEASURED 0x01u /* every dot carries x_mm, y_mm, radius_mm */

typedef struct {
    int16_t row, col;
    dc_q16 u, v;         /* centre, px */
    dc_q16 major, minor; /* full axes, px, major >= minor >= 0 */
    dc_q16 angle_deg;    /* [0, 180) */
    dc_q16 residual;     /* RMS fit residual, px, >= 0 */
    uint16_t contrast;
    uint16_t edge_points;
    dc_q16 x_mm, y_mm, radius_mm; /* on the work plane; only when measured */
} dc_wire_dot;

#define DC_DOTS_FIXED_SIZE 28
#define DC_DOT_SIZE 32
#define DC_DOT_MEASURED_SIZE 44

typedef struct {
    uint32_t frame_id;
    uint64_t timestamp_us;
    uint8_t status, reason; /* dc_detect_status, dc_detect_reason */
    uint8_t flags;          /* DC_DOTS_FLAG_* */
    uint32_t detect_time_us;
    uint16_t width, height;
    uint16_t dot_count;       /* <= DC_TARGET_MAX_DOTS */
    uint16_t candidate_count; /* ellipse candidates seen */
    /* Encode: dot_count dots. Decode: the caller points this at an array of
     * dots_cap entries before calling; nothing else is written. */
    dc_wire_dot *dots;
    uint32_t dots_cap;
} dc_msg_dots;

/* WRITE_CALIB and CALIB carry one record; the record bytes are borrowed
 * (on decode: from the payload) and decoded into calib. */
typedef struct {
    const uint8_t *record;
    uint32_t record_len;
    dc_calib calib;                          /* decode only */
    uint8_t auth_tag_len;                    /* WRITE_CALIB only; 0 until signing exists */
    uint8_t auth_tag[DC_WIRE_AUTH_TAG_MAX];
    uint8_t slot;                            /* CALIB only: store slot it was read from (0 = A, 1 = B) */
} dc_msg_calib;

/* PROVISION_KEY: the new key, and a tag by the current key when one is
 * already set (empty otherwise). */
typedef struct {
    uint8_t key_len; /* DC_WIRE_KEY_MIN..DC_WIRE_KEY_MAX */
    uint8_t key[DC_WIRE_KEY_MAX];
    uint8_t auth_tag_len; /* <= DC_WIRE_AUTH_TAG_MAX */
    uint8_t auth_tag[DC_WIRE_AUTH_TAG_MAX];
} dc_msg_provision_key;

/* PREVIEW limits (PROTOCOL.md 3.7). The smallest width keeps the scale
 * factor at most 8192 / 16 = 512, so a box of 512 x 512 grey levels sums
 * in a uint32. */
#define DC_PREVIEW_MIN_WIDTH 16
#define DC_PREVIEW_MAX_WIDTH 1024
#define DC_PREVIEW_MAX_HEIGHT 1024
#define DC_PREVIEW_MIN_CHUNK 64
#define DC_PREVIEW_MAX_CHUNK 4096
#define DC_PREVIEW_MAX_RATE_MFPS 10000u
#define DC_PREVIEW_SIZE 8
#define DC_PREVIEW_CHUNK_FIXED_SIZE 20

/* PREVIEW: all three 0 turns previews off; otherwise each is in its range. */
typedef struct {
    uint16_t max_width;     /* DC_PREVIEW_MIN_WIDTH..DC_PREVIEW_MAX_WIDTH px */
    uint16_t max_chunk;     /* pixel bytes per PREVIEW_CHUNK, DC_PREVIEW_MIN_CHUNK..DC_PREVIEW_MAX_CHUNK */
    uint32_t max_rate_mfps; /* previews per second x 1000, 1..DC_PREVIEW_MAX_RATE_MFPS */
} dc_msg_preview;

/* PREVIEW_CHUNK: pixels offset .. offset + length - 1 of a width x height
 * 8-bit frame, row-major; preview pixel (x, y) is the rounded mean of the
 * scale x scale sensor pixels from (x * scale, y * scale). The wire's
 * total_size is width x height; it is not a field here. */
typedef struct {
    uint32_t frame_id; /* the DOTS frame_id of the frame it shows */
    uint16_t width, height; /* 1..DC_PREVIEW_MAX_WIDTH / _HEIGHT */
    uint16_t scale;         /* >= 1; width and height x scale <= 8192 */
    uint32_t offset;
    uint16_t length;        /* 1..DC_PREVIEW_MAX_CHUNK, offset + length <= width x height */
    const uint8_t *data;    /* length bytes; on decode borrowed from the payload */
} dc_msg_preview_chunk;

typedef struct {
    uint8_t acked_type;
    uint16_t acked_seq;
    uint32_t value; /* e.g. the CRC of a stored record; 0 when meaningless */
} dc_msg_ack;

typedef enum {
    DC_NAK_BAD_FRAME = 1,      /* payload failed to decode */
    DC_NAK_UNKNOWN_TYPE = 2,   /* message type not handled by this side */
    DC_NAK_BAD_TARGET = 3,     /* SET_TARGET spec rejected */
    DC_NAK_BAD_STATE = 4,      /* not allowed now (e.g. CAPTURE while free-running) */
    DC_NAK_NO_TARGET = 5,      /* streaming asked for before SET_TARGET */
    DC_NAK_NO_CALIB = 6,       /* READ_CALIB, measure mode: nothing stored */
    DC_NAK_CALIB_INVALID = 7,  /* WRITE_CALIB record refused by dc_calib_validate */
    DC_NAK_CALIB_MISMATCH = 8, /* record's serial or image size is not this camera's */
    DC_NAK_STORE_FAILED = 9,   /* flash write or read-back failed */
    DC_NAK_AUTH_FAILED = 10,   /* WRITE_CALIB tag refused */
    DC_NAK_BUSY = 11,          /* try again later */
    DC_NAK_INTERNAL = 12,      /* anything else; see the text */
    DC_NAK_WRITE_PROTECTED = 13, /* the board's write-protect line is asserted */
    DC_NAK_BAD_PREVIEW = 14,     /* PREVIEW outside its limits, or one this sensor cannot make */
} dc_nak_code;

#define DC_NAK_CODE_MAX 14

typedef struct {
    uint8_t acked_type;
    uint16_t acked_seq;
    uint16_t code; /* dc_nak_code */
    dc_wire_text text;
} dc_msg_nak;

typedef enum { DC_LOG_DEBUG = 0, DC_LOG_INFO = 1, DC_LOG_WARN = 2, DC_LOG_ERROR = 3 } dc_log_level;

typedef struct {
    uint8_t level;
    uint64_t uptime_ms;
    dc_wire_text text;
} dc_msg_log;

typedef struct {
    uint32_t frames;          /* frames detected since start */
    uint32_t dropped;         /* frames the pipeline could not keep up with */
    uint32_t detect_mean_us;
    uint32_t detect_max_us;
    uint32_t rate_mfps;       /* measured frame rate, milli-fps */
    uint64_t uptime_ms;
    dc_frame_stats link;      /* the camera's receive counters */
} dc_msg_stats;

typedef struct {
    uint8_t type; /* dc_msg_type */
    union {
        dc_msg_hello hello;
        dc_msg_info info;
        dc_msg_set_target set_target;
        dc_msg_start_stream start_stream;
        dc_msg_dots dots;
        dc_msg_calib calib; /* WRITE_CALIB and CALIB */
        dc_msg_ack ack;
        dc_msg_nak nak;
        dc_msg_log log;
        dc_msg_stats stats;
        dc_msg_provision_key provision_key;
        dc_msg_preview preview;
        dc_msg_preview_chunk preview_chunk;
    } u;
    /* When a decode fails with DC_WIRE_E_CALIB: the record's own status. */
    dc_calib_status calib_status;
} dc_msg;

/* Writes m's payload (no frame header) into out; *written gets its length.
 * Fields are range-checked as on decode, so a bad message never leaves. */
dc_wire_status dc_wire_encode(const dc_msg *m, uint8_t *out, size_t cap, size_t *written);

/* Decodes a payload of the given type into *m. For DOTS set m->u.dots.dots
 * and dots_cap first. Pointers in *m borrow from payload. */
dc_wire_status dc_wire_decode(uint8_t type, const uint8_t *payload, size_t len, dc_msg *m);

/* Largest payload a message of this type can have (0 for unknown types). */
size_t dc_wire_max_payload(uint8_t type);

/* "HELLO", "DOTS", ...; NULL for unknown types. */
const char *dc_wire_type_name(uint8_t type);
const char *dc_wire_status_text(dc_wire_status s);
const char *dc_nak_code_name(uint16_t code);

/* Copies a NUL-terminated string into a dc_wire_name / dc_wire_text;
 * returns DC_WIRE_E_STRING if it is too long or not valid UTF-8. */
dc_wire_status dc_wire_name_set(dc_wire_name *dst, const char *src);
dc_wire_status dc_wire_text_set(dc_wire_text *dst, const char *src);

#endif
