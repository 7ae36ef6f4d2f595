/* Framing and the streaming decoder. The acceptance test feeds a stream in
 * which valid frames are interleaved with garbage, truncated frames, frames
 * with flipped bits, frames over the size limit and frames with bad length
 * fields, in random chunk sizes; every valid frame must come out intact and
 * every bad one must be counted once. Buffers are heap-allocated at their
 * exact size so ASan sees any access beyond them. */
#include "tests/c/test_util.h"

#include "common/bytes.h"
#include "common/crc32c.h"
#include "common/frame.h"

static uint32_t rng_state = 0x9E3779B9u;
static uint32_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 17;
    rng_state ^= rng_state << 5;
    return rng_state;
}
static uint32_t rnd_below(uint32_t n) { return rnd() % n; }

typedef struct {
    uint8_t *bytes;
    size_t len, cap;
} stream;

static void stream_add(stream *s, const uint8_t *p, size_t n)
{
    if (s->len + n > s->cap) {
        s->cap = (s->len + n) * 2;
        s->bytes = realloc(s->bytes, s->cap);
        assert_non_null(s->bytes);
    }
    memcpy(s->bytes + s->len, p, n);
    s->len += n;
}

/* Encodes a frame into a fresh exact-size heap buffer. */
static uint8_t *encode_frame(uint8_t type, uint16_t seq, const uint8_t *payload, size_t n, size_t *len)
{
    size_t cap = DC_FRAME_MAX_ENCODED(n);
    uint8_t *tmp = malloc(cap);
    assert_non_null(tmp);
    assert_int_equal(dc_frame_encode(type, seq, payload, n, tmp, cap, len), DC_FRAME_OK);
    return tmp;
}

/* A frame whose header is hand-made (version, declared length), with a
 * correct CRC, so only the header check can reject it. */
static uint8_t *encode_raw(uint8_t version, uint32_t declared, const uint8_t *payload, size_t n, size_t *len)
{
    size_t body = DC_FRAME_HEADER_SIZE + n;
    uint8_t *raw = malloc(body + 4);
    assert_non_null(raw);
    raw[0] = version;
    raw[1] = 0x07;
    dc_put_u16le(raw + 2, 99);
    dc_put_u32le(raw + 4, declared);
    if (n > 0)
        memcpy(raw + DC_FRAME_HEADER_SIZE, payload, n);
    dc_put_u32le(raw + body, dc_crc32c(raw, body));
    uint8_t *out = malloc(DC_COBS_MAX_ENCODED(body + 4) + 2);
    assert_non_null(out);
    size_t enc = 0;
    out[0] = 0;
    assert_int_equal(dc_cobs_encode(raw, body + 4, out + 1, DC_COBS_MAX_ENCODED(body + 4), &enc), DC_COBS_OK);
    out[1 + enc] = 0;
    *len = enc + 2;
    free(raw);
    return out;
}

static void fill_random(uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++)
        p[i] = (uint8_t)rnd();
}

static void test_encode_layout(void **state)
{
    (void)state;
    uint8_t out[64];
    size_t n = 0;
    const uint8_t payload[] = {0xAA, 0x00, 0xBB};
    assert_int_equal(dc_frame_encode(0x0B, 0x0102, payload, 3, out, sizeof out, &n), DC_FRAME_OK);
    /* Decode by hand: 0x00, COBS(01 0B 02 01 03 00 00 00 AA 00 BB crc), 0x00 */
    assert_int_equal(out[0], 0x00);
    assert_int_equal(out[n - 1], 0x00);
    assert_null(memchr(out + 1, 0, n - 2));
    uint8_t dec[64];
    size_t m = 0;
    assert_int_equal(dc_cobs_decode(out + 1, n - 2, dec, sizeof dec, &m), DC_COBS_OK);
    assert_int_equal(m, 8 + 3 + 4);
    const uint8_t head[] = {0x01, 0x0B, 0x02, 0x01, 0x03, 0x00, 0x00, 0x00, 0xAA, 0x00, 0xBB};
    assert_memory_equal(dec, head, sizeof head);
    assert_int_equal(dc_get_u32le(dec + 11), dc_crc32c(head, sizeof head));
    assert_true(n <= DC_FRAME_MAX_ENCODED(3));
}

static void test_encode_limits(void **state)
{
    (void)state;
    uint8_t out[8];
    size_t n;
    static uint8_t big[DC_FRAME_MAX_PAYLOAD + 1];
    assert_int_equal(dc_frame_encode(1, 0, big, sizeof big, out, sizeof out, &n), DC_FRAME_E_TOO_BIG);
    assert_int_equal(dc_frame_encode(1, 0, big, 10, out, sizeof out, &n), DC_FRAME_E_SPACE);
    assert_int_equal(dc_frame_encode(1, 0, NULL, 10, out, sizeof out, &n), DC_FRAME_E_ARG);
}

/* Large frames cross many 254-byte COBS groups, including payloads of
 * exactly the lengths where a group ends at the frame's end. */
static void test_round_trip_group_boundaries(void **state)
{
    (void)state;
    size_t cap = DC_FRAME_DECODED_SIZE(4000);
    uint8_t *buf = malloc(cap);
    dc_frame_decoder d;
    dc_frame_decoder_init(&d, buf, cap);
    for (size_t n = 230; n < 4000; n += (n < 520 ? 1 : 251)) {
        uint8_t *payload = malloc(n);
        for (size_t i = 0; i < n; i++)
            payload[i] = (uint8_t)(i % 7 == 0 && n % 2 ? 0 : 1 + i % 200);
        size_t len = 0;
        uint8_t *wire = encode_frame(3, (uint16_t)n, payload, n, &len);
        dc_frame f;
        int got = 0;
        size_t used = dc_frame_decoder_feed(&d, wire, len, &f, &got);
        assert_int_equal(got, 1);
        assert_int_equal(used, len);
        assert_int_equal(f.type, 3);
        assert_int_equal(f.seq, (uint16_t)n);
        assert_int_equal(f.payload_len, n);
        assert_memory_equal(f.payload, payload, n);
        free(wire);
        free(payload);
    }
    assert_int_equal(d.stats.cobs_errors + d.stats.crc_errors + d.stats.too_short + d.stats.oversize, 0);
    free(buf);
}

typedef struct {
    uint8_t type;
    uint16_t seq;
    uint8_t *payload;
    size_t len;
} expected_frame;

enum { BAD_GARBAGE, BAD_TRUNCATED, BAD_FLIPPED, BAD_OVERSIZE, BAD_LENGTH_FIELD, BAD_VERSION, BAD_KINDS };

static void test_stream_with_every_kind_of_damage(void **state)
{
    (void)state;
    const size_t limit = 4096; /* the receiver's payload limit */
    const int frames = 240;
    size_t cap = DC_FRAME_DECODED_SIZE(limit);
    uint8_t *buf = malloc(cap);
    dc_frame_decoder d;
    dc_frame_decoder_init(&d, buf, cap);

    stream s = {NULL, 0, 0};
    expected_frame *want = calloc(frames, sizeof *want);
    int bad[BAD_KINDS] = {0};
    for (int i = 0; i < frames; i++) {
        int kind = i % (BAD_KINDS + 1); /* one clean gap in every seven */
        size_t n = 0;
        uint8_t *w;
        static uint8_t junk[10000];
        if (kind == BAD_GARBAGE) {
            size_t g = 1 + rnd_below(400);
            for (size_t k = 0; k < g; k++)
                junk[k] = (uint8_t)(1 + rnd_below(255)); /* zero-free: one chunk */
            stream_add(&s, junk, g);
            bad[kind]++;
        } else if (kind == BAD_TRUNCATED) {
            size_t pn = rnd_below(300);
            fill_random(junk, pn);
            w = encode_frame(5, 7, junk, pn, &n);
            stream_add(&s, w, 2 + rnd_below((uint32_t)n - 3)); /* keep the leading 0, lose 1+ content bytes */
            free(w);
            bad[kind]++;
        } else if (kind == BAD_FLIPPED) {
            size_t pn = rnd_below(600);
            fill_random(junk, pn);
            w = encode_frame(6, 8, junk, pn, &n);
            size_t at;
            uint8_t mask;
            do { /* a flip that makes a 0x00 would split the frame in two */
                at = 1 + rnd_below((uint32_t)n - 2);
                mask = (uint8_t)(1u << rnd_below(8));
            } while ((w[at] ^ mask) == 0);
            w[at] ^= mask;
            stream_add(&s, w, n);
            free(w);
            bad[kind]++;
        } else if (kind == BAD_OVERSIZE) {
            size_t pn = limit + 1 + rnd_below(5000);
            fill_random(junk, pn);
            w = encode_frame(7, 9, junk, pn, &n);
            stream_add(&s, w, n);
            free(w);
            bad[kind]++;
        } else if (kind == BAD_LENGTH_FIELD) {
            size_t pn = rnd_below(100);
            fill_random(junk, pn);
            uint32_t declared = i % 2 ? 0xFFFFFFF0u : (uint32_t)pn + 1;
            w = encode_raw(DC_PROTOCOL_VERSION, declared, junk, pn, &n);
            stream_add(&s, w, n);
            free(w);
            bad[kind]++;
        } else if (kind == BAD_VERSION) {
            w = encode_raw(DC_PROTOCOL_VERSION + 1, 4, (const uint8_t *)"abcd", 4, &n);
            stream_add(&s, w, n);
            free(w);
            bad[kind]++;
        }
        /* ... then one valid frame */
        expected_frame *e = &want[i];
        e->type = (uint8_t)(1 + rnd_below(15));
        e->seq = (uint16_t)rnd();
        e->len = i % 17 == 0 ? limit : rnd_below(1500); /* some exactly at the limit */
        e->payload = malloc(e->len + 1);
        fill_random(e->payload, e->len);
        w = encode_frame(e->type, e->seq, e->payload, e->len, &n);
        stream_add(&s, w, n);
        free(w);
    }

    int got_count = 0;
    size_t at = 0;
    while (at < s.len) {
        size_t chunk = 1 + rnd_below(700);
        if (chunk > s.len - at)
            chunk = s.len - at;
        uint8_t *piece = malloc(chunk); /* exact size: ASan catches over-reads */
        memcpy(piece, s.bytes + at, chunk);
        size_t off = 0;
        while (off < chunk) {
            dc_frame f;
            int got = 0;
            off += dc_frame_decoder_feed(&d, piece + off, chunk - off, &f, &got);
            if (!got)
                continue;
            assert_true(got_count < frames);
            expected_frame *e = &want[got_count++];
            assert_int_equal(f.type, e->type);
            assert_int_equal(f.seq, e->seq);
            assert_int_equal(f.payload_len, e->len);
            if (e->len)
                assert_memory_equal(f.payload, e->payload, e->len);
        }
        free(piece);
        at += chunk;
    }
    assert_int_equal(got_count, frames);
    assert_int_equal(d.stats.frames, frames);
    assert_int_equal(d.stats.oversize, bad[BAD_OVERSIZE]);
    assert_int_equal(d.stats.bad_length, bad[BAD_LENGTH_FIELD]);
    assert_int_equal(d.stats.bad_version, bad[BAD_VERSION]);
    assert_int_equal(d.stats.cobs_errors + d.stats.crc_errors + d.stats.too_short,
                     bad[BAD_GARBAGE] + bad[BAD_TRUNCATED] + bad[BAD_FLIPPED]);
    /* With this many cases each of these kinds must have occurred. */
    assert_true(d.stats.cobs_errors > 0);
    assert_true(d.stats.crc_errors > 0);
    assert_true(d.stats.too_short > 0);
    print_message("stream %zu bytes: %u frames, cobs %u crc %u short %u oversize %u length %u version %u\n", s.len,
                  d.stats.frames, d.stats.cobs_errors, d.stats.crc_errors, d.stats.too_short, d.stats.oversize,
                  d.stats.bad_length, d.stats.bad_version);
    for (int i = 0; i < frames; i++)
        free(want[i].payload);
    free(want);
    free(s.bytes);
    free(buf);
}

static void test_empty_frames_and_null_input(void **state)
{
    (void)state;
    uint8_t buf[64];
    dc_frame_decoder d;
    dc_frame_decoder_init(&d, buf, sizeof buf);
    const uint8_t zeros[10] = {0};
    dc_frame f;
    int got = 1;
    assert_int_equal(dc_frame_decoder_feed(&d, zeros, sizeof zeros, &f, &got), sizeof zeros);
    assert_int_equal(got, 0);
    dc_frame_stats none = {0, 0, 0, 0, 0, 0, 0};
    assert_memory_equal(&d.stats, &none, sizeof none);
    assert_int_equal(dc_frame_decoder_feed(&d, NULL, 5, &f, &got), 0);
    /* A decoder with no buffer counts everything as oversize, writes nothing. */
    dc_frame_decoder_init(&d, NULL, 100);
    uint8_t wire[32];
    size_t n;
    assert_int_equal(dc_frame_encode(1, 1, NULL, 0, wire, sizeof wire, &n), DC_FRAME_OK);
    dc_frame_decoder_feed(&d, wire, n, &f, &got);
    assert_int_equal(got, 0);
    assert_int_equal(d.stats.oversize, 1);
}

/* Two frames in one feed: the first call stops right after the first. */
static void test_feed_stops_after_each_frame(void **state)
{
    (void)state;
    uint8_t wire[64], buf[64];
    size_t a, b;
    assert_int_equal(dc_frame_encode(1, 10, (const uint8_t *)"x", 1, wire, sizeof wire, &a), DC_FRAME_OK);
    assert_int_equal(dc_frame_encode(2, 11, (const uint8_t *)"yz", 2, wire + a, sizeof wire - a, &b), DC_FRAME_OK);
    dc_frame_decoder d;
    dc_frame_decoder_init(&d, buf, sizeof buf);
    dc_frame f;
    int got;
    size_t used = dc_frame_decoder_feed(&d, wire, a + b, &f, &got);
    assert_int_equal(got, 1);
    assert_int_equal(used, a);
    assert_int_equal(f.seq, 10);
    used = dc_frame_decoder_feed(&d, wire + a, b, &f, &got);
    assert_int_equal(got, 1);
    assert_int_equal(f.seq, 11);
    assert_memory_equal(f.payload, "yz", 2);
}

DC_TEST_MAIN(
    cmocka_unit_test(test_encode_layout),
    cmocka_unit_test(test_encode_limits),
    cmocka_unit_test(test_round_trip_group_boundaries),
    cmocka_unit_test(test_stream_with_every_kind_of_damage),
    cmocka_unit_test(test_empty_frames_and_null_input),
    cmocka_unit_test(test_feed_stops_after_each_frame))
