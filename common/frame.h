/* Framing: one message on the byte stream is
 *
 *   0x00  COBS( header(8) || payload || CRC-32C(header || payload), LE u32 )  0x00
 *
 * header = version u8, type u8, sequence u16 LE, payload length u32 LE.
 * The leading 0x00 lets a receiver that saw a cut frame or line noise
 * resynchronise on the very next frame; a receiver ignores empty frames.
 * See common/PROTOCOL.md for the full specification. */
#ifndef DC_COMMON_FRAME_H
#define DC_COMMON_FRAME_H

#include <stddef.h>
#include <stdint.h>

#include "common/cobs.h"

#define DC_PROTOCOL_VERSION 1
#define DC_FRAME_HEADER_SIZE 8
#define DC_FRAME_CRC_SIZE 4
#define DC_FRAME_OVERHEAD (DC_FRAME_HEADER_SIZE + DC_FRAME_CRC_SIZE)
/* Largest payload any message may have (256 KiB): above the largest DOTS
 * (2048 measured dots, 90 KiB) and WRITE_CALIB (about 131 KiB). */
#define DC_FRAME_MAX_PAYLOAD (256u * 1024u)
/* Decoded bytes (header + payload + CRC) of a frame with n payload bytes. */
#define DC_FRAME_DECODED_SIZE(n) ((n) + DC_FRAME_OVERHEAD)
/* Bytes on the wire, both delimiters included, for n payload bytes. */
#define DC_FRAME_MAX_ENCODED(n) (DC_COBS_MAX_ENCODED(DC_FRAME_DECODED_SIZE(n)) + 2)

typedef enum {
    DC_FRAME_OK = 0,
    DC_FRAME_E_ARG = -1,      /* NULL pointer */
    DC_FRAME_E_TOO_BIG = -2,  /* payload over DC_FRAME_MAX_PAYLOAD */
    DC_FRAME_E_SPACE = -3,    /* output buffer too small */
} dc_frame_status;

/* Encodes one frame, both delimiters included, into out (cap bytes). */
dc_frame_status dc_frame_encode(uint8_t type, uint16_t seq, const uint8_t *payload, size_t payload_len,
                                uint8_t *out, size_t cap, size_t *written);

/* One received frame; payload points into the decoder's buffer and stays
 * valid until the next call of dc_frame_decoder_feed. */
typedef struct {
    uint8_t version;
    uint8_t type;
    uint16_t seq;
    const uint8_t *payload;
    uint32_t payload_len;
} dc_frame;

/* What the decoder has seen. Every non-empty chunk between two 0x00
 * delimiters increments exactly one of these. */
typedef struct {
    uint32_t frames;      /* valid frames returned */
    uint32_t cobs_errors; /* a COBS group ran past the delimiter */
    uint32_t crc_errors;  /* CRC-32C trailer does not match */
    uint32_t oversize;    /* more decoded bytes than the buffer holds; dropped while arriving */
    uint32_t too_short;   /* fewer than header + CRC bytes */
    uint32_t bad_version; /* CRC good, protocol version not DC_PROTOCOL_VERSION */
    uint32_t bad_length;  /* CRC good, length field disagrees with the frame or is over the limit */
} dc_frame_stats;

/* Streaming decoder over a caller-given buffer; no allocation. A buffer of
 * DC_FRAME_DECODED_SIZE(n) bytes accepts payloads up to n bytes. */
typedef struct {
    uint8_t *buf;
    size_t cap;
    size_t len;
    uint8_t group_left;   /* data bytes still due in the current COBS group */
    uint8_t group_code;   /* code byte of the current group, 0 before the first */
    uint8_t discarding;   /* dropping bytes until the next delimiter */
    dc_frame_stats stats;
} dc_frame_decoder;

void dc_frame_decoder_init(dc_frame_decoder *d, uint8_t *buf, size_t cap);

/* Consumes bytes from data until one valid frame is complete or the input
 * is used up. Returns the number of bytes consumed; *got is 1 when *frame
 * holds a frame (call again with the rest of the input), else 0. */
size_t dc_frame_decoder_feed(dc_frame_decoder *d, const uint8_t *data, size_t len, dc_frame *frame, int *got);

#endif
