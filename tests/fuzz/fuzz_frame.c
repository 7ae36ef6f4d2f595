/* Fuzz target: the streaming frame decoder (common/frame.h) and the
 * frame encoder, with every accepted frame passed on to the message
 * decoder as the camera and the host do.
 *
 * Input: bytes 0-1 (u16 LE) the decoder's buffer size (0: the largest
 * frame), byte 2 the chunking (bit 7: round-trip mode), then the stream.
 *   stream mode: the bytes are fed in chunks of input-chosen sizes (0
 *     included); every counter and every returned frame must match an
 *     independent, whole-chunk model of PROTOCOL.md's "Receiving" table.
 *   round-trip mode: byte 3 type, bytes 4-5 seq, the rest the payload;
 *     the encoded frame must fit DC_FRAME_MAX_ENCODED, hold 0x00 only at
 *     its ends, refuse a buffer one byte short, and decode in chunks into
 *     exactly sized buffer to the same frame (one byte less: oversize). */
#include <string.h>

#include "common/bytes.h"
#include "common/crc32c.h"
#include "common/frame.h"
#include "common/wire.h"
#include "tests/fuzz/fuzz_util.h"

#define FULL_CAP DC_FRAME_DECODED_SIZE(DC_FRAME_MAX_PAYLOAD)

static uint8_t model_buf[FULL_CAP];
static uint8_t wire_out[DC_FRAME_MAX_PAYLOAD];
static dc_wire_dot wire_dots[DC_TARGET_MAX_DOTS];

typedef struct {
    dc_frame_stats stats;
    /* the valid frames, in order: where each starts in model_frames */
    size_t count;
} model_result;

/* Up to this many expected frames are remembered for comparison. */
#define MODEL_FRAMES_MAX 64
static struct {
    uint8_t type;
    uint16_t seq;
    size_t at, len; /* payload in model_payloads */
} model_frames[MODEL_FRAMES_MAX];
static uint8_t model_payloads[FULL_CAP];
static size_t model_payload_used;

/* Judges one chunk (the bytes between two delimiters) as a whole. */
static void model_chunk(const uint8_t *c, size_t n, size_t cap, model_result *r, int terminated)
{
    size_t stored = 0, i = 0;
    int overflow = 0, cut = 0, first = 1;
    uint8_t prev_code = 0;
    while (i < n && !overflow) {
        uint8_t code = c[i++];
        if (!first && prev_code != 0xFF) {
            if (stored >= cap)
                overflow = 1;
            else
                model_buf[stored++] = 0;
        }
        first = 0;
        prev_code = code;
        for (unsigned k = 0; k + 1 < code && !overflow; k++) {
            if (i >= n) {
                cut = 1;
                break;
            }
            if (stored >= cap)
                overflow = 1;
            else
                model_buf[stored++] = c[i++];
        }
    }
    if (overflow) {
        r->stats.oversize++;
        return;
    }
    if (!terminated)
        return;
    if (cut) {
        r->stats.cobs_errors++;
    } else if (stored < DC_FRAME_OVERHEAD) {
        r->stats.too_short++;
    } else if (dc_crc32c(model_buf, stored - 4) != dc_get_u32le(model_buf + stored - 4)) {
        r->stats.crc_errors++;
    } else if (model_buf[0] != DC_PROTOCOL_VERSION) {
        r->stats.bad_version++;
    } else if (dc_get_u32le(model_buf + 4) > DC_FRAME_MAX_PAYLOAD ||
               dc_get_u32le(model_buf + 4) != stored - DC_FRAME_OVERHEAD) {
        r->stats.bad_length++;
    } else {
        r->stats.frames++;
        if (r->count < MODEL_FRAMES_MAX) {
            size_t plen = stored - DC_FRAME_OVERHEAD;
            model_frames[r->count].type = model_buf[1];
            model_frames[r->count].seq = dc_get_u16le(model_buf + 2);
            model_frames[r->count].at = model_payload_used;
            model_frames[r->count].len = plen;
            memcpy(model_payloads + model_payload_used, model_buf + DC_FRAME_HEADER_SIZE, plen);
            model_payload_used += plen;
        }
        r->count++;
    }
}

static void model_stream(const uint8_t *s, size_t n, size_t cap, model_result *r)
{
    memset(r, 0, sizeof *r);
    model_payload_used = 0;
    size_t start = 0;
    for (size_t i = 0; i <= n; i++) {
        if (i == n || s[i] == 0) {
            if (i > start)
                model_chunk(s + start, i - start, cap, r, i < n);
            start = i + 1;
        }
    }
}

static void check_stats_equal(const dc_frame_stats *a, const dc_frame_stats *b)
{
    FUZZ_CHECK(a->frames == b->frames);
    FUZZ_CHECK(a->cobs_errors == b->cobs_errors);
    FUZZ_CHECK(a->crc_errors == b->crc_errors);
    FUZZ_CHECK(a->oversize == b->oversize);
    FUZZ_CHECK(a->too_short == b->too_short);
    FUZZ_CHECK(a->bad_version == b->bad_version);
    FUZZ_CHECK(a->bad_length == b->bad_length);
}

/* What the receiver does next with a frame: decode the message; an
 * accepted one must re-encode to the same payload. */
static void decode_message(const dc_frame *f)
{
    dc_msg m;
    memset(&m, 0, sizeof m);
    m.u.dots.dots = wire_dots;
    m.u.dots.dots_cap = DC_TARGET_MAX_DOTS;
    if (dc_wire_decode(f->type, f->payload, f->payload_len, &m) != DC_WIRE_OK)
        return;
    size_t written = 0;
    FUZZ_CHECK(dc_wire_encode(&m, wire_out, sizeof wire_out, &written) == DC_WIRE_OK);
    FUZZ_CHECK(written == f->payload_len && memcmp(wire_out, f->payload, written) == 0);
}

/* Feeds s in chunks of sizes from the generator; calls back per frame. */
static size_t feed_in_chunks(dc_frame_decoder *d, const uint8_t *s, size_t n, uint8_t chunking,
                             void (*on_frame)(const dc_frame *, size_t, void *), void *ctx)
{
    uint32_t rng = 0x1234567u + chunking;
    size_t chunk_max = 1 + (size_t)(chunking & 0x3F) * 8;
    size_t at = 0, frames = 0;
    while (at < n) {
        size_t want = fuzz_next(&rng) % (chunk_max + 1); /* 0 included */
        if (want > n - at)
            want = n - at;
        size_t done = 0;
        do {
            dc_frame f;
            int got = 0;
            size_t used = dc_frame_decoder_feed(d, s + at + done, want - done, &f, &got);
            FUZZ_CHECK(used <= want - done);
            FUZZ_CHECK(got == 0 || got == 1);
            done += used;
            if (got) {
                FUZZ_CHECK(f.version == DC_PROTOCOL_VERSION);
                FUZZ_CHECK(f.payload_len <= DC_FRAME_MAX_PAYLOAD);
                FUZZ_CHECK(f.payload >= d->buf && f.payload + f.payload_len + 4 <= d->buf + d->cap);
                on_frame(&f, frames++, ctx);
            } else {
                FUZZ_CHECK(done == want); /* without a frame the whole chunk is consumed */
            }
        } while (done < want);
        at += want;
    }
    return frames;
}

static void on_stream_frame(const dc_frame *f, size_t index, void *ctx)
{
    (void)ctx;
    if (index < MODEL_FRAMES_MAX) {
        FUZZ_CHECK(f->type == model_frames[index].type && f->seq == model_frames[index].seq);
        FUZZ_CHECK(f->payload_len == model_frames[index].len);
        FUZZ_CHECK(memcmp(f->payload, model_payloads + model_frames[index].at, f->payload_len) == 0);
    }
    decode_message(f);
}

typedef struct {
    uint8_t type;
    uint16_t seq;
    const uint8_t *payload;
    size_t len;
    size_t seen;
} expected_frame;

static void on_round_trip_frame(const dc_frame *f, size_t index, void *ctx)
{
    expected_frame *e = ctx;
    (void)index;
    e->seen++;
    FUZZ_CHECK(f->type == e->type && f->seq == e->seq && f->payload_len == e->len);
    FUZZ_CHECK(e->len == 0 || memcmp(f->payload, e->payload, e->len) == 0);
    decode_message(f);
}

static void round_trip(const uint8_t *s, size_t n, uint8_t chunking)
{
    if (n < 3)
        return;
    expected_frame e = {s[0], (uint16_t)(s[1] | s[2] << 8), s + 3, n - 3, 0};
    size_t cap = DC_FRAME_MAX_ENCODED(e.len);
    uint8_t *wire = malloc(cap);
    FUZZ_CHECK(wire != NULL);
    size_t written = 0;
    FUZZ_CHECK(dc_frame_encode(e.type, e.seq, e.len ? e.payload : NULL, e.len, wire, cap, &written) ==
               DC_FRAME_OK);
    FUZZ_CHECK(written <= cap && written >= DC_FRAME_OVERHEAD + 2);
    FUZZ_CHECK(wire[0] == 0 && wire[written - 1] == 0);
    FUZZ_CHECK(memchr(wire + 1, 0, written - 2) == NULL);
    size_t ignored = 0;
    FUZZ_CHECK(dc_frame_encode(e.type, e.seq, e.len ? e.payload : NULL, e.len, wire, written - 1, &ignored) ==
               DC_FRAME_E_SPACE);
    FUZZ_CHECK(dc_frame_encode(e.type, e.seq, e.len ? e.payload : NULL, e.len, wire, cap, &written) ==
               DC_FRAME_OK);

    size_t tight = DC_FRAME_DECODED_SIZE(e.len);
    uint8_t *buf = malloc(tight);
    FUZZ_CHECK(buf != NULL);
    dc_frame_decoder d;
    dc_frame_decoder_init(&d, buf, tight);
    FUZZ_CHECK(feed_in_chunks(&d, wire, written, chunking, on_round_trip_frame, &e) == 1);
    FUZZ_CHECK(e.seen == 1 && d.stats.frames == 1);
    FUZZ_CHECK(d.stats.cobs_errors + d.stats.crc_errors + d.stats.oversize + d.stats.too_short +
                   d.stats.bad_version + d.stats.bad_length ==
               0);

    /* One byte less of buffer: the frame is dropped as oversize, and the
     * decoder still takes the same frame right after it. */
    dc_frame_decoder_init(&d, buf, tight - 1);
    e.seen = 0;
    FUZZ_CHECK(feed_in_chunks(&d, wire, written, chunking, on_round_trip_frame, &e) == 0);
    FUZZ_CHECK(d.stats.oversize == 1 && d.stats.frames == 0);
    free(buf);
    free(wire);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 3 || size > FULL_CAP)
        return 0;
    size_t cap = (size_t)(data[0] | data[1] << 8);
    uint8_t chunking = data[2];
    const uint8_t *s = data + 3;
    size_t n = size - 3;
    if (chunking & 0x80) {
        if (n <= DC_FRAME_MAX_PAYLOAD + 3)
            round_trip(s, n, chunking);
        return 0;
    }
    /* The full buffer is static (ASan guards globals too); a small one is
     * exactly sized on the heap. */
    static uint8_t full[FULL_CAP];
    uint8_t *buf = cap == 0 ? full : malloc(cap);
    FUZZ_CHECK(buf != NULL);
    if (cap == 0)
        cap = FULL_CAP;
    dc_frame_decoder d;
    dc_frame_decoder_init(&d, buf, cap);
    model_result expected;
    model_stream(s, n, cap, &expected);
    size_t frames = feed_in_chunks(&d, s, n, chunking, on_stream_frame, NULL);
    FUZZ_CHECK(frames == expected.count);
    check_stats_equal(&d.stats, &expected.stats);
    if (buf != full)
        free(buf);
    return 0;
}
