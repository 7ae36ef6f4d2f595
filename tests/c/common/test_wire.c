/* Message codecs: round trips of every type, each decoder error on the
 * input that should cause it, and a mutation fuzz (run under ASan too):
 * whatever a decoder accepts must re-encode to exactly the same bytes. */
#include "tests/c/test_util.h"

#include "firmware/vision/detect.h"
#include "tests/c/common/golden.h"

static golden_case cases[GOLDEN_COUNT];
static uint8_t payload[DC_FRAME_MAX_PAYLOAD];
static dc_wire_dot dots_out[DC_TARGET_MAX_DOTS];

static int setup(void **state)
{
    (void)state;
    golden_build_record();
    golden_messages(cases);
    return golden_record_len ? 0 : -1;
}

static const golden_case *find(const char *file)
{
    for (int i = 0; i < GOLDEN_COUNT; i++)
        if (strcmp(cases[i].file, file) == 0)
            return &cases[i];
    return NULL;
}

static size_t encode(const dc_msg *m)
{
    size_t n = 0;
    assert_int_equal(dc_wire_encode(m, payload, sizeof payload, &n), DC_WIRE_OK);
    assert_true(n <= dc_wire_max_payload(m->type));
    return n;
}

static dc_wire_status decode(uint8_t type, const uint8_t *p, size_t n, dc_msg *m)
{
    memset(m, 0xA5, sizeof *m); /* decoders must not rely on a zeroed struct */
    m->u.dots.dots = dots_out;
    m->u.dots.dots_cap = DC_TARGET_MAX_DOTS;
    return dc_wire_decode(type, p, n, m);
}

/* DOTS carries the detector's numbers unchanged: when detect.h gains a
 * status or reason, wire.h (and PROTOCOL.md) must follow. */
static void test_dots_ranges_follow_the_detector(void **state)
{
    (void)state;
    assert_int_equal(DC_WIRE_STATUS_MAX, DC_DETECT_NOT_FOUND);
    assert_int_equal(DC_WIRE_REASON_MAX, DC_REASON_BAD_ARGUMENT);
    assert_int_equal(DC_DETECT_NOT_FOUND, 2); /* wire_dots.c's NOT_FOUND rule */
}

static void test_every_type_round_trips(void **state)
{
    (void)state;
    static uint8_t again[DC_FRAME_MAX_PAYLOAD];
    int seen[DC_MSG_TYPE_LAST + 1] = {0};
    for (int i = 0; i < GOLDEN_COUNT; i++) {
        size_t n = encode(&cases[i].msg);
        dc_msg m;
        assert_int_equal(decode(cases[i].msg.type, payload, n, &m), DC_WIRE_OK);
        size_t n2 = 0;
        assert_int_equal(dc_wire_encode(&m, again, sizeof again, &n2), DC_WIRE_OK);
        assert_int_equal(n2, n);
        assert_memory_equal(again, payload, n);
        seen[cases[i].msg.type] = 1;
    }
    for (int t = DC_MSG_TYPE_FIRST; t <= DC_MSG_TYPE_LAST; t++) {
        assert_true(seen[t]);
        assert_non_null(dc_wire_type_name((uint8_t)t));
    }
    assert_null(dc_wire_type_name(0));
    assert_null(dc_wire_type_name(DC_MSG_TYPE_LAST + 1));
}

static void test_decoded_fields(void **state)
{
    (void)state;
    dc_msg m;
    size_t n = encode(&find("info.bin")->msg);
    assert_int_equal(decode(DC_MSG_INFO, payload, n, &m), DC_WIRE_OK);
    assert_string_equal(m.u.info.serial.text, "DC-0001");
    assert_string_equal(m.u.info.sensor.text, "imx219");
    assert_int_equal(m.u.info.width, 1640);
    assert_int_equal(m.u.info.calib_crc, 0x1234ABCDu);

    n = encode(&find("set_target.bin")->msg);
    assert_int_equal(decode(DC_MSG_SET_TARGET, payload, n, &m), DC_WIRE_OK);
    assert_int_equal(m.u.set_target.target.cols, 8);
    assert_int_equal(m.u.set_target.target.rows, 6);
    assert_int_equal(m.u.set_target.target.pitch_um, 24000);
    assert_int_equal(m.u.set_target.target.diameter_um, 9600);

    const golden_case *g = find("dots.bin");
    n = encode(&g->msg);
    assert_int_equal(n, DC_DOTS_FIXED_SIZE + 3 * DC_DOT_MEASURED_SIZE);
    assert_int_equal(decode(DC_MSG_DOTS, payload, n, &m), DC_WIRE_OK);
    assert_int_equal(m.u.dots.dot_count, 3);
    assert_int_equal(m.u.dots.timestamp_us, 0x0001020304050607ull);
    for (int i = 0; i < 3; i++) {
        const dc_wire_dot *a = &golden_dot_array[i], *b = &dots_out[i];
        assert_true(a->row == b->row && a->col == b->col && a->u == b->u && a->v == b->v);
        assert_true(a->major == b->major && a->minor == b->minor && a->angle_deg == b->angle_deg);
        assert_true(a->x_mm == b->x_mm && a->y_mm == b->y_mm && a->radius_mm == b->radius_mm);
    }

    n = encode(&find("calib.bin")->msg);
    assert_int_equal(decode(DC_MSG_CALIB, payload, n, &m), DC_WIRE_OK);
    assert_int_equal(m.u.calib.slot, 1);
    assert_int_equal(m.u.calib.calib.width, 640);
    assert_true(m.u.calib.calib.has_table);
    assert_ptr_equal(m.u.calib.record, payload + 5); /* borrowed, not copied */
}

static void test_truncated_and_trailing(void **state)
{
    (void)state;
    static uint8_t buf[8192];
    for (int i = 0; i < GOLDEN_COUNT; i++) {
        size_t n = encode(&cases[i].msg);
        memcpy(buf, payload, n);
        dc_msg m;
        buf[n] = 0;
        assert_int_equal(decode(cases[i].msg.type, buf, n + 1, &m), DC_WIRE_E_TRAILING);
        for (size_t cut = 0; cut < n; cut += (n > 300 ? 97 : 1))
            assert_int_not_equal(decode(cases[i].msg.type, buf, cut, &m), DC_WIRE_OK);
    }
}

static void test_string_rules(void **state)
{
    (void)state;
    dc_msg m;
    dc_wire_name name;
    assert_int_equal(dc_wire_name_set(&name, "0123456789012345678901234567890123"), DC_WIRE_E_STRING);
    assert_int_equal(dc_wire_name_set(&name, "\xC0\xAF"), DC_WIRE_E_STRING); /* overlong '/' */
    assert_int_equal(dc_wire_name_set(&name, "\xED\xA0\x80"), DC_WIRE_E_STRING); /* surrogate */
    assert_int_equal(dc_wire_name_set(&name, "\xF4\x90\x80\x80"), DC_WIRE_E_STRING); /* > U+10FFFF */
    assert_int_equal(dc_wire_name_set(&name, "\xE2\x9C"), DC_WIRE_E_STRING); /* cut short */
    assert_int_equal(dc_wire_name_set(&name, "\xF0\x9F\x93\xB7 ok"), DC_WIRE_OK);
    const uint8_t with_nul[] = {3, 'a', 0, 'b'};
    assert_int_equal(decode(DC_MSG_HELLO, with_nul, sizeof with_nul, &m), DC_WIRE_E_STRING);
    uint8_t too_long[40];
    too_long[0] = 33;
    memset(too_long + 1, 'a', 33);
    assert_int_equal(decode(DC_MSG_HELLO, too_long, 34, &m), DC_WIRE_E_STRING);
    too_long[0] = 32;
    assert_int_equal(decode(DC_MSG_HELLO, too_long, 33, &m), DC_WIRE_OK);
    const uint8_t claims_more[] = {10, 'a', 'b'};
    assert_int_equal(decode(DC_MSG_HELLO, claims_more, sizeof claims_more, &m), DC_WIRE_E_SHORT);
}

static void test_set_target_is_parsed(void **state)
{
    (void)state;
    dc_msg m;
    const char *bad = "dots:9x:30";
    uint8_t p[80];
    p[0] = (uint8_t)strlen(bad);
    memcpy(p + 1, bad, p[0]);
    assert_int_equal(decode(DC_MSG_SET_TARGET, p, 1u + p[0], &m), DC_WIRE_E_TARGET);
    dc_msg out;
    memset(&out, 0, sizeof out);
    out.type = DC_MSG_SET_TARGET;
    strcpy(out.u.set_target.spec, bad);
    out.u.set_target.spec_len = (uint8_t)strlen(bad);
    size_t n;
    assert_int_equal(dc_wire_encode(&out, payload, sizeof payload, &n), DC_WIRE_E_TARGET);
    const char *longest = "adots:100x20:999.999:d999.998";
    p[0] = (uint8_t)strlen(longest);
    memcpy(p + 1, longest, p[0]);
    assert_int_equal(decode(DC_MSG_SET_TARGET, p, 1u + p[0], &m), DC_WIRE_OK);
    assert_int_equal(m.u.set_target.target.kind, DC_GRID_ASYMMETRIC);
    p[0] = 65;
    memset(p + 1, 'a', 65);
    assert_int_equal(decode(DC_MSG_SET_TARGET, p, 66, &m), DC_WIRE_E_STRING);
}

static void test_range_checks(void **state)
{
    (void)state;
    dc_msg m;
    const uint8_t stream_bad_mode[] = {3, 0, 0, 0, 0, 0, 0, 0};
    const uint8_t stream_bad_flag[] = {0, 0x80, 0, 0, 0, 0, 0, 0};
    const uint8_t stream_reserved[] = {0, 0, 1, 0, 0, 0, 0, 0};
    assert_int_equal(decode(DC_MSG_START_STREAM, stream_bad_mode, 8, &m), DC_WIRE_E_RANGE);
    assert_int_equal(decode(DC_MSG_START_STREAM, stream_bad_flag, 8, &m), DC_WIRE_E_RESERVED);
    assert_int_equal(decode(DC_MSG_START_STREAM, stream_reserved, 8, &m), DC_WIRE_E_RESERVED);
    const uint8_t ack_unknown[] = {0x40, 1, 0, 0, 0, 0, 0};
    assert_int_equal(decode(DC_MSG_ACK, ack_unknown, 7, &m), DC_WIRE_E_RANGE);
    const uint8_t nak_code0[] = {0x40, 1, 0, 0, 0, 0};
    assert_int_equal(decode(DC_MSG_NAK, nak_code0, 6, &m), DC_WIRE_E_RANGE);
    const uint8_t nak_unknown_type_ok[] = {0x40, 1, 0, 2, 0, 0};
    assert_int_equal(decode(DC_MSG_NAK, nak_unknown_type_ok, 6, &m), DC_WIRE_OK);
    /* a code newer than this side's table: taken, by number, and canonical */
    const uint8_t nak_newer_code[] = {0x40, 1, 0, 200, 0, 0};
    assert_int_equal(decode(DC_MSG_NAK, nak_newer_code, 6, &m), DC_WIRE_OK);
    assert_int_equal(m.u.nak.code, 200);
    assert_null(dc_nak_code_name(200));
    size_t sent = 0;
    uint8_t nak_out[16];
    assert_int_equal(dc_wire_encode(&m, nak_out, sizeof nak_out, &sent), DC_WIRE_OK);
    assert_int_equal(sent, sizeof nak_newer_code);
    assert_memory_equal(nak_out, nak_newer_code, sent);
    const uint8_t log_level4[] = {4, 0, 0, 0, 0, 0, 0, 0, 0, 0};
    assert_int_equal(decode(DC_MSG_LOG, log_level4, 10, &m), DC_WIRE_E_RANGE);
    assert_int_equal(decode(0x40, NULL, 0, &m), DC_WIRE_E_TYPE);
    assert_int_equal(decode(DC_MSG_CAPTURE, (const uint8_t *)"x", 1, &m), DC_WIRE_E_TRAILING);

    dc_msg s = find("stats.bin")->msg;
    s.u.stats.detect_mean_us = s.u.stats.detect_max_us + 1;
    size_t n;
    assert_int_equal(dc_wire_encode(&s, payload, sizeof payload, &n), DC_WIRE_E_RANGE);
    dc_msg info = find("info.bin")->msg;
    info.u.info.calib_present = 0; /* but a sequence and CRC given */
    assert_int_equal(dc_wire_encode(&info, payload, sizeof payload, &n), DC_WIRE_E_RANGE);
    info = find("info.bin")->msg;
    info.u.info.capabilities = 0x100;
    assert_int_equal(dc_wire_encode(&info, payload, sizeof payload, &n), DC_WIRE_E_RESERVED);
    assert_int_equal(dc_wire_encode(&find("info.bin")->msg, payload, 10, &n), DC_WIRE_E_SPACE);
}

static void test_dots_checks(void **state)
{
    (void)state;
    dc_msg m, d = find("dots.bin")->msg;
    dc_wire_dot local[3];
    memcpy(local, golden_dot_array, sizeof local);
    d.u.dots.dots = local;
    size_t n;
    local[2].row = 0; /* (0,3) after (0,1)... then (0,1) again: not row-major */
    local[2].col = 1;
    assert_int_equal(dc_wire_encode(&d, payload, sizeof payload, &n), DC_WIRE_E_RANGE);
    memcpy(local, golden_dot_array, sizeof local);
    local[0].u = 1640 * DC_Q16_ONE; /* beyond the last pixel's edge */
    assert_int_equal(dc_wire_encode(&d, payload, sizeof payload, &n), DC_WIRE_E_RANGE);
    memcpy(local, golden_dot_array, sizeof local);
    local[1].minor = local[1].major + 1;
    assert_int_equal(dc_wire_encode(&d, payload, sizeof payload, &n), DC_WIRE_E_RANGE);
    memcpy(local, golden_dot_array, sizeof local);
    local[1].angle_deg = 180 * DC_Q16_ONE;
    assert_int_equal(dc_wire_encode(&d, payload, sizeof payload, &n), DC_WIRE_E_RANGE);
    memcpy(local, golden_dot_array, sizeof local);
    dc_msg nf = d;
    nf.u.dots.status = 2; /* NOT_FOUND with dots and no reason */
    assert_int_equal(dc_wire_encode(&nf, payload, sizeof payload, &n), DC_WIRE_E_RANGE);
    nf.u.dots.dot_count = DC_TARGET_MAX_DOTS + 1;
    nf.u.dots.status = 1;
    assert_int_equal(dc_wire_encode(&nf, payload, sizeof payload, &n), DC_WIRE_E_COUNT);

    n = encode(&d);
    memset(&m, 0, sizeof m);
    m.u.dots.dots = dots_out;
    m.u.dots.dots_cap = 2; /* the caller has room for fewer dots than sent */
    assert_int_equal(dc_wire_decode(DC_MSG_DOTS, payload, n, &m), DC_WIRE_E_COUNT);
    m.u.dots.dots = NULL;
    m.u.dots.dots_cap = 100;
    assert_int_equal(dc_wire_decode(DC_MSG_DOTS, payload, n, &m), DC_WIRE_E_COUNT);
    payload[14] = 0; /* clear the measured flag: now 3 * 12 bytes are left over */
    assert_int_equal(decode(DC_MSG_DOTS, payload, n, &m), DC_WIRE_E_TRAILING);
}

static void put_preview(uint8_t *p, uint16_t width, uint16_t chunk, uint32_t rate)
{
    dc_put_u16le(p, width);
    dc_put_u16le(p + 2, chunk);
    dc_put_u32le(p + 4, rate);
}

static void test_preview_request_limits(void **state)
{
    (void)state;
    dc_msg m;
    uint8_t p[DC_PREVIEW_SIZE];
    const struct {
        uint16_t width, chunk;
        uint32_t rate;
        dc_wire_status want;
    } reqs[] = {
        {0, 0, 0, DC_WIRE_OK},           {16, 64, 1, DC_WIRE_OK},           {1024, 4096, 10000, DC_WIRE_OK},
        {640, 4096, 5000, DC_WIRE_OK},   {15, 64, 1, DC_WIRE_E_RANGE},      {1025, 64, 1, DC_WIRE_E_RANGE},
        {16, 63, 1, DC_WIRE_E_RANGE},    {16, 4097, 1, DC_WIRE_E_RANGE},    {16, 64, 0, DC_WIRE_E_RANGE},
        {16, 64, 10001, DC_WIRE_E_RANGE}, {0, 64, 0, DC_WIRE_E_RANGE},      {0, 0, 1, DC_WIRE_E_RANGE},
    };
    for (size_t i = 0; i < sizeof reqs / sizeof reqs[0]; i++) {
        put_preview(p, reqs[i].width, reqs[i].chunk, reqs[i].rate);
        assert_int_equal(decode(DC_MSG_PREVIEW, p, sizeof p, &m), reqs[i].want);
        dc_msg out;
        memset(&out, 0, sizeof out);
        out.type = DC_MSG_PREVIEW;
        out.u.preview.max_width = reqs[i].width;
        out.u.preview.max_chunk = reqs[i].chunk;
        out.u.preview.max_rate_mfps = reqs[i].rate;
        size_t n = 0;
        assert_int_equal(dc_wire_encode(&out, payload, sizeof payload, &n), reqs[i].want);
        if (reqs[i].want == DC_WIRE_OK) {
            assert_int_equal(n, DC_PREVIEW_SIZE);
            assert_memory_equal(payload, p, n);
            assert_int_equal(m.u.preview.max_width, reqs[i].width);
            assert_int_equal(m.u.preview.max_chunk, reqs[i].chunk);
            assert_int_equal(m.u.preview.max_rate_mfps, reqs[i].rate);
        }
    }
}

static void test_preview_chunk_rules(void **state)
{
    (void)state;
    dc_msg m, c = find("preview_chunk.bin")->msg;
    size_t n = encode(&c);
    assert_int_equal(n, DC_PREVIEW_CHUNK_FIXED_SIZE + GOLDEN_PREVIEW_DATA);
    assert_int_equal(dc_get_u32le(payload + 10), 518u * 388u); /* total_size on the wire */
    assert_int_equal(decode(DC_MSG_PREVIEW_CHUNK, payload, n, &m), DC_WIRE_OK);
    assert_int_equal(m.u.preview_chunk.frame_id, 123456);
    assert_int_equal(m.u.preview_chunk.scale, 5);
    assert_int_equal(m.u.preview_chunk.offset, 518u * 388u - GOLDEN_PREVIEW_DATA);
    assert_ptr_equal(m.u.preview_chunk.data, payload + DC_PREVIEW_CHUNK_FIXED_SIZE); /* borrowed */
    assert_memory_equal(m.u.preview_chunk.data, golden_preview_data, GOLDEN_PREVIEW_DATA);

    /* total_size must be width x height */
    dc_put_u32le(payload + 10, 518u * 388u + 1u);
    assert_int_equal(decode(DC_MSG_PREVIEW_CHUNK, payload, n, &m), DC_WIRE_E_RANGE);
    n = encode(&c);
    dc_put_u16le(payload + 18, GOLDEN_PREVIEW_DATA - 1); /* one byte more than it says */
    assert_int_equal(decode(DC_MSG_PREVIEW_CHUNK, payload, n, &m), DC_WIRE_E_TRAILING);
    dc_put_u16le(payload + 18, GOLDEN_PREVIEW_DATA + 1); /* one byte fewer */
    assert_int_equal(decode(DC_MSG_PREVIEW_CHUNK, payload, n, &m), DC_WIRE_E_RANGE); /* and past the end */
    dc_msg t = c;
    t.u.preview_chunk.offset -= 1; /* the same length, one pixel earlier: fine */
    assert_int_equal(decode(DC_MSG_PREVIEW_CHUNK, payload, encode(&t), &m), DC_WIRE_OK);
    t.u.preview_chunk.offset = 518u * 388u - GOLDEN_PREVIEW_DATA + 1; /* past total_size */
    assert_int_equal(dc_wire_encode(&t, payload, sizeof payload, &n), DC_WIRE_E_RANGE);
    t = c;
    t.u.preview_chunk.length = 0;
    assert_int_equal(dc_wire_encode(&t, payload, sizeof payload, &n), DC_WIRE_E_RANGE);
    static uint8_t big[DC_PREVIEW_MAX_CHUNK + 1];
    t.u.preview_chunk.data = big;
    t.u.preview_chunk.offset = 0;
    t.u.preview_chunk.length = DC_PREVIEW_MAX_CHUNK;
    assert_int_equal(encode(&t), dc_wire_max_payload(DC_MSG_PREVIEW_CHUNK));
    t.u.preview_chunk.length = DC_PREVIEW_MAX_CHUNK + 1;
    assert_int_equal(dc_wire_encode(&t, payload, sizeof payload, &n), DC_WIRE_E_RANGE);
    t = c;
    t.u.preview_chunk.data = NULL;
    assert_int_equal(dc_wire_encode(&t, payload, sizeof payload, &n), DC_WIRE_E_ARG);
    /* sizes: 1..1024 each, and the frame shown at most 8192 px */
    const struct {
        uint16_t w, h, scale;
        dc_wire_status want;
    } sizes[] = {
        {1024, 1024, 8, DC_WIRE_OK},    {1025, 1, 1, DC_WIRE_E_RANGE}, {1, 1025, 1, DC_WIRE_E_RANGE},
        {0, 10, 1, DC_WIRE_E_RANGE},    {1024, 10, 9, DC_WIRE_E_RANGE}, {1, 1, 8192, DC_WIRE_OK},
        {1, 2, 4097, DC_WIRE_E_RANGE},  {16, 16, 0, DC_WIRE_E_RANGE},
    };
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        t = c;
        t.u.preview_chunk.width = sizes[i].w;
        t.u.preview_chunk.height = sizes[i].h;
        t.u.preview_chunk.scale = sizes[i].scale;
        t.u.preview_chunk.offset = 0;
        t.u.preview_chunk.length = 1;
        assert_int_equal(dc_wire_encode(&t, payload, sizeof payload, &n), sizes[i].want);
    }
    assert_string_equal(dc_wire_type_name(DC_MSG_PREVIEW_CHUNK), "PREVIEW_CHUNK");
    assert_string_equal(dc_nak_code_name(DC_NAK_BAD_PREVIEW), "BAD_PREVIEW");
}

static void test_largest_messages_fit_a_frame(void **state)
{
    (void)state;
    static dc_wire_dot many[DC_TARGET_MAX_DOTS];
    dc_msg d = find("dots.bin")->msg;
    for (int i = 0; i < DC_TARGET_MAX_DOTS; i++) {
        many[i] = golden_dot_array[0];
        many[i].row = (int16_t)(i / 64);
        many[i].col = (int16_t)(i % 64);
    }
    d.u.dots.dots = many;
    d.u.dots.dot_count = DC_TARGET_MAX_DOTS;
    size_t n = encode(&d);
    assert_int_equal(n, dc_wire_max_payload(DC_MSG_DOTS));
    assert_true(n <= DC_FRAME_MAX_PAYLOAD);
    dc_msg m;
    assert_int_equal(decode(DC_MSG_DOTS, payload, n, &m), DC_WIRE_OK);
    assert_int_equal(m.u.dots.dot_count, DC_TARGET_MAX_DOTS);
    for (int t = DC_MSG_TYPE_FIRST; t <= DC_MSG_TYPE_LAST; t++)
        assert_true(dc_wire_max_payload((uint8_t)t) <= DC_FRAME_MAX_PAYLOAD);
}

static void test_bad_record_inside_write_calib(void **state)
{
    (void)state;
    size_t n = encode(&find("write_calib.bin")->msg);
    payload[4 + 300] ^= 0x01; /* inside the record */
    dc_msg m;
    assert_int_equal(decode(DC_MSG_WRITE_CALIB, payload, n, &m), DC_WIRE_E_CALIB);
    assert_int_equal(m.calib_status, DC_CALIB_E_CRC);
    dc_msg w = find("write_calib.bin")->msg;
    w.u.calib.auth_tag_len = DC_WIRE_AUTH_TAG_MAX + 1;
    assert_int_equal(dc_wire_encode(&w, payload, sizeof payload, &n), DC_WIRE_E_RANGE);
    w.u.calib.auth_tag_len = 16;
    memset(w.u.calib.auth_tag, 0x5A, 16);
    n = encode(&w);
    assert_int_equal(decode(DC_MSG_WRITE_CALIB, payload, n, &m), DC_WIRE_OK);
    assert_int_equal(m.u.calib.auth_tag_len, 16);
    assert_int_equal(m.u.calib.auth_tag[15], 0x5A);
}

/* Mutations of real messages: whatever decodes must be canonical. */
static void test_mutation_fuzz(void **state)
{
    (void)state;
    static uint8_t buf[8192], again[DC_FRAME_MAX_PAYLOAD];
    uint32_t x = 0xC0FFEE;
    long accepted = 0, tried = 0;
    for (int i = 0; i < GOLDEN_COUNT; i++) {
        size_t n = encode(&cases[i].msg);
        int rounds = n > 300 ? 300 : 2000;
        for (int r = 0; r < rounds; r++) {
            memcpy(buf, payload, n);
            size_t len = n;
            int edits = 1 + (int)((x >> 7) % 3);
            for (int e = 0; e < edits && len > 0; e++) {
                x = x * 1664525u + 1013904223u;
                buf[(x >> 8) % len] = (uint8_t)(x >> 24);
            }
            x = x * 1664525u + 1013904223u;
            if ((x >> 20) % 5 == 0)
                len = (x >> 4) % (len + 1);
            dc_msg m;
            tried++;
            if (decode(cases[i].msg.type, buf, len, &m) != DC_WIRE_OK)
                continue;
            accepted++;
            size_t n2 = 0;
            assert_int_equal(dc_wire_encode(&m, again, sizeof again, &n2), DC_WIRE_OK);
            assert_int_equal(n2, len);
            assert_memory_equal(again, buf, len);
        }
    }
    print_message("mutation fuzz: %ld payloads, %ld accepted, all canonical\n", tried, accepted);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_dots_ranges_follow_the_detector),
        cmocka_unit_test(test_every_type_round_trips),
        cmocka_unit_test(test_decoded_fields),
        cmocka_unit_test(test_truncated_and_trailing),
        cmocka_unit_test(test_string_rules),
        cmocka_unit_test(test_set_target_is_parsed),
        cmocka_unit_test(test_range_checks),
        cmocka_unit_test(test_dots_checks),
        cmocka_unit_test(test_preview_request_limits),
        cmocka_unit_test(test_preview_chunk_rules),
        cmocka_unit_test(test_largest_messages_fit_a_frame),
        cmocka_unit_test(test_bad_record_inside_write_calib),
        cmocka_unit_test(test_mutation_fuzz),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
