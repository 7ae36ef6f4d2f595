/* Consistent Overhead Byte Stuffing (Cheshire and Baker, 1999): rewrites a
 * block of bytes so that it contains no 0x00, at a cost of at most one byte
 * per 254, so 0x00 can delimit frames on a byte stream. Each group starts
 * with a code byte c (1..255): c - 1 data bytes follow, then an implied 0x00
 * unless c is 255 or the group ends the block. */
#ifndef DC_COMMON_COBS_H
#define DC_COMMON_COBS_H

#include <stddef.h>
#include <stdint.h>

/* Largest encoding of n bytes (no delimiter included). */
#define DC_COBS_MAX_ENCODED(n) ((n) + (n) / 254 + 1)

typedef enum {
    DC_COBS_OK = 0,
    DC_COBS_E_ARG = -1,   /* NULL buffer */
    DC_COBS_E_SPACE = -2, /* output buffer too small */
    DC_COBS_E_ZERO = -3,  /* decode: a 0x00 byte inside the encoded block */
    DC_COBS_E_CUT = -4,   /* decode: a group runs past the end of the block */
} dc_cobs_status;

/* Encodes len bytes of src into dst (cap bytes); *written gets the length.
 * src and dst must not overlap. */
dc_cobs_status dc_cobs_encode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap, size_t *written);

/* The same encoding of a block given in pieces (a frame's header, payload
 * and CRC), without joining them first: dc_cobs_begin, dc_cobs_put for each
 * piece in order, then dc_cobs_end for the length. After an error the
 * encoder is spent. */
typedef struct {
    uint8_t *dst;
    size_t cap;
    size_t len;     /* bytes of dst used */
    size_t code_at; /* where the open group's code byte goes */
    uint8_t code;   /* the open group's code so far; 0 when the last group is full and closed */
} dc_cobs_encoder;

dc_cobs_status dc_cobs_begin(dc_cobs_encoder *e, uint8_t *dst, size_t cap);
dc_cobs_status dc_cobs_put(dc_cobs_encoder *e, const uint8_t *src, size_t len);
size_t dc_cobs_end(dc_cobs_encoder *e);

/* Decodes one encoded block (without its delimiter). */
dc_cobs_status dc_cobs_decode(const uint8_t *src, size_t len, uint8_t *dst, size_t cap, size_t *written);

#endif
