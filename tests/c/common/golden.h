/* The messages frozen in tests/vectors/, described field by field. The same
 * contents are written out independently in tests/py/test_wire_reference.py
 * (for a reference codec written from PROTOCOL.md alone) and in
 * tests/py/test_vectors.py (for the host codec): descriptions of one message
 * that must all give the committed bytes. tests/c/common/gen_vectors.c
 * writes the files from this one, for `make vectors` only. */
#ifndef DC_TEST_GOLDEN_H
#define DC_TEST_GOLDEN_H

#include "common/bytes.h"
#include "common/calib.h"
#include "common/frame.h"
#include "common/image.h"
#include "common/wire.h"

/* Golden values are binary fractions, so these are exact (den a power of 2). */
#define Q32(num, den) ((int64_t)(num) * ((int64_t)1 << 32) / (den))
#define Q48(num, den) ((int64_t)(num) * ((int64_t)1 << 48) / (den))

#define GOLDEN_TABLE_STEP 64
#define GOLDEN_TABLE_NX 11
#define GOLDEN_TABLE_NY 9

static uint8_t golden_table_bytes[GOLDEN_TABLE_NX * GOLDEN_TABLE_NY * 8];

/* 640x480, rational model, pose and an 11x9 table of barrel-like offsets:
 * node (i, j) -> du = (i - 5) * (|j - 4| + 1) * 1/8 px, dv = (j - 4) * (|i - 5| + 1) * 3/16 px. */
static inline void golden_calib(dc_calib *c)
{
    memset(c, 0, sizeof *c);
    c->sequence = 7;
    strcpy(c->serial, "DC-0001");
    c->width = 640;
    c->height = 480;
    c->model = DC_CALIB_MODEL_RATIONAL8;
    c->fx = Q32(1601, 2);   /* 800.5 */
    c->fy = Q32(12817, 16); /* 801.0625 */
    c->cx = Q32(1279, 4);   /* 319.75 */
    c->cy = Q32(1929, 8);   /* 241.125 */
    c->skew = 0;
    /* -0.2109375 0.09375 0.0009765625 -0.00048828125 -0.03125 0.125 -0.0625 12.5 */
    const int64_t k[8] = {Q48(-27, 128), Q48(3, 32), Q48(1, 1024), Q48(-1, 2048),
                          Q48(-1, 32),   Q48(1, 8),  Q48(-1, 16),  Q48(25, 2)};
    memcpy(c->dist, k, sizeof k);
    c->has_pose = 1;
    /* 90 degrees about z, exactly representable. */
    const dc_q30 r[9] = {0, -DC_Q30_ONE, 0, DC_Q30_ONE, 0, 0, 0, 0, DC_Q30_ONE};
    memcpy(c->rotation, r, sizeof r);
    c->translation_mm[0] = Q32(-241, 2);  /* -120.5 */
    c->translation_mm[1] = Q32(-161, 2);  /* -80.5 */
    c->translation_mm[2] = Q32(4001, 8); /* 500.125 */
    c->has_table = 1;
    c->table_step_px = GOLDEN_TABLE_STEP;
    c->table_nodes_x = GOLDEN_TABLE_NX;
    c->table_nodes_y = GOLDEN_TABLE_NY;
    for (int j = 0; j < GOLDEN_TABLE_NY; j++)
        for (int i = 0; i < GOLDEN_TABLE_NX; i++) {
            int32_t du = (i - 5) * ((j > 4 ? j - 4 : 4 - j) + 1) * (DC_Q16_ONE / 8);
            int32_t dv = (j - 4) * ((i > 5 ? i - 5 : 5 - i) + 1) * (3 * DC_Q16_ONE / 16);
            uint8_t *p = golden_table_bytes + 8 * (j * GOLDEN_TABLE_NX + i);
            dc_put_u32le(p, (uint32_t)du);
            dc_put_u32le(p + 4, (uint32_t)dv);
        }
    c->table_data = golden_table_bytes;
}

static uint8_t golden_record[4096];
static size_t golden_record_len;

static inline void golden_build_record(void)
{
    dc_calib c;
    golden_calib(&c);
    if (dc_calib_encode(&c, golden_record, sizeof golden_record, &golden_record_len) != DC_CALIB_OK)
        golden_record_len = 0;
}

static dc_wire_dot golden_dot_array[3];

/* The last 300 bytes of a 518 x 388 preview (2592 x 1944 at scale 5). */
#define GOLDEN_PREVIEW_DATA 300
static uint8_t golden_preview_data[GOLDEN_PREVIEW_DATA];

typedef struct {
    const char *file;
    uint16_t seq;
    dc_msg msg;
} golden_case;

#define GOLDEN_COUNT 20

/* Fills cases[GOLDEN_COUNT]; call golden_build_record first. */
static inline void golden_messages(golden_case *cases)
{
    memset(cases, 0, sizeof(golden_case) * GOLDEN_COUNT);
    int n = 0;
    golden_case *g;

    g = &cases[n++];
    g->file = "hello.bin";
    g->seq = 1;
    g->msg.type = DC_MSG_HELLO;
    dc_wire_name_set(&g->msg.u.hello.host_version, "dotcal 0.1.0");

    g = &cases[n++];
    g->file = "info.bin";
    g->seq = 1;
    g->msg.type = DC_MSG_INFO;
    dc_msg_info *info = &g->msg.u.info;
    dc_wire_name_set(&info->serial, "DC-0001");
    dc_wire_name_set(&info->firmware_version, "0.1.0");
    info->protocol_version = 1;
    dc_wire_name_set(&info->board, "emulator");
    dc_wire_name_set(&info->sensor, "imx219");
    info->width = 1640;
    info->height = 1232;
    info->calib_present = 1;
    info->calib_sequence = 7;
    info->calib_crc = 0x1234ABCDu;
    info->max_rate_mfps = 30000;
    info->capabilities = DC_INFO_CAP_TRIGGER | DC_INFO_CAP_MEASURE;

    g = &cases[n++];
    g->file = "set_target.bin";
    g->seq = 2;
    g->msg.type = DC_MSG_SET_TARGET;
    strcpy(g->msg.u.set_target.spec, "dots:8x6:24:d9.6");
    g->msg.u.set_target.spec_len = (uint8_t)strlen("dots:8x6:24:d9.6");

    g = &cases[n++];
    g->file = "start_stream.bin";
    g->seq = 3;
    g->msg.type = DC_MSG_START_STREAM;
    g->msg.u.start_stream.mode = DC_STREAM_TRIGGER;
    g->msg.u.start_stream.flags = DC_STREAM_FLAG_MEASURE;
    g->msg.u.start_stream.max_rate_mfps = 15000;

    g = &cases[n++];
    g->file = "stop_stream.bin";
    g->seq = 4;
    g->msg.type = DC_MSG_STOP_STREAM;

    g = &cases[n++];
    g->file = "capture.bin";
    g->seq = 5;
    g->msg.type = DC_MSG_CAPTURE;

    g = &cases[n++];
    g->file = "dots.bin";
    g->seq = 0xBEEF;
    g->msg.type = DC_MSG_DOTS;
    dc_msg_dots *dots = &g->msg.u.dots;
    dots->frame_id = 123456;
    dots->timestamp_us = 0x0001020304050607ull;
    dots->status = 1; /* PARTIAL */
    dots->reason = 0;
    dots->flags = DC_DOTS_FLAG_MEASURED;
    dots->detect_time_us = 8421;
    dots->width = 1640;
    dots->height = 1232;
    dots->dot_count = 3;
    dots->candidate_count = 5;
    for (int i = 0; i < 3; i++) {
        dc_wire_dot *d = &golden_dot_array[i];
        d->row = (int16_t)(i / 2);
        d->col = (int16_t)(i % 2 + 3 * (i / 2));
        d->u = (100 + 60 * i) * DC_Q16_ONE + DC_Q16_HALF;
        d->v = (200 + 7 * i) * DC_Q16_ONE + DC_Q16_ONE / 4;
        d->major = 20 * DC_Q16_ONE + 1234 * i;
        d->minor = 18 * DC_Q16_ONE;
        d->angle_deg = (30 + 45 * i) * DC_Q16_ONE;
        d->residual = DC_Q16_ONE / 20;
        d->contrast = (uint16_t)(150 - i);
        d->edge_points = (uint16_t)(64 + i);
        d->x_mm = -24 * i * DC_Q16_ONE;
        d->y_mm = 24 * (i / 2) * DC_Q16_ONE;
        d->radius_mm = 48 * DC_Q16_ONE / 10;
    }
    dots->dots = golden_dot_array;
    dots->dots_cap = 3;

    g = &cases[n++];
    g->file = "dots_not_found.bin";
    g->seq = 0xBEF0;
    g->msg.type = DC_MSG_DOTS;
    g->msg.u.dots.frame_id = 123457;
    g->msg.u.dots.timestamp_us = 0x0001020304060000ull;
    g->msg.u.dots.status = 2;
    g->msg.u.dots.reason = 5; /* NO_GRID */
    g->msg.u.dots.detect_time_us = 5012;
    g->msg.u.dots.width = 1640;
    g->msg.u.dots.height = 1232;
    g->msg.u.dots.candidate_count = 2;

    g = &cases[n++];
    g->file = "write_calib.bin";
    g->seq = 6;
    g->msg.type = DC_MSG_WRITE_CALIB;
    g->msg.u.calib.record = golden_record;
    g->msg.u.calib.record_len = (uint32_t)golden_record_len;

    g = &cases[n++];
    g->file = "read_calib.bin";
    g->seq = 7;
    g->msg.type = DC_MSG_READ_CALIB;

    g = &cases[n++];
    g->file = "calib.bin";
    g->seq = 7;
    g->msg.type = DC_MSG_CALIB;
    g->msg.u.calib.record = golden_record;
    g->msg.u.calib.record_len = (uint32_t)golden_record_len;
    g->msg.u.calib.slot = 1;

    g = &cases[n++];
    g->file = "ack.bin";
    g->seq = 6;
    g->msg.type = DC_MSG_ACK;
    g->msg.u.ack.acked_type = DC_MSG_WRITE_CALIB;
    g->msg.u.ack.acked_seq = 6;
    g->msg.u.ack.value = 0xCAFEF00Du;

    g = &cases[n++];
    g->file = "nak.bin";
    g->seq = 2;
    g->msg.type = DC_MSG_NAK;
    g->msg.u.nak.acked_type = DC_MSG_SET_TARGET;
    g->msg.u.nak.acked_seq = 2;
    g->msg.u.nak.code = DC_NAK_BAD_TARGET;
    dc_wire_text_set(&g->msg.u.nak.text, "expected ROWS after 'x'");

    g = &cases[n++];
    g->file = "log.bin";
    g->seq = 8;
    g->msg.type = DC_MSG_LOG;
    g->msg.u.log.level = DC_LOG_WARN;
    g->msg.u.log.uptime_ms = 3723004;
    dc_wire_text_set(&g->msg.u.log.text, "sensor at 71 \xC2\xB0" "C, slowing to 10 fps");

    g = &cases[n++];
    g->file = "get_stats.bin";
    g->seq = 9;
    g->msg.type = DC_MSG_GET_STATS;

    g = &cases[n++];
    g->file = "stats.bin";
    g->seq = 9;
    g->msg.type = DC_MSG_STATS;
    dc_msg_stats *st = &g->msg.u.stats;
    st->frames = 1000;
    st->dropped = 3;
    st->detect_mean_us = 8100;
    st->detect_max_us = 12050;
    st->rate_mfps = 29970;
    st->uptime_ms = 86400000ull * 3;
    st->link.frames = 250;
    st->link.cobs_errors = 1;
    st->link.crc_errors = 2;
    st->link.oversize = 3;
    st->link.too_short = 4;
    st->link.bad_version = 5;
    st->link.bad_length = 6;

    g = &cases[n++];
    g->file = "hello_utf8.bin";
    g->seq = 0xFFFF;
    g->msg.type = DC_MSG_HELLO;
    dc_wire_name_set(&g->msg.u.hello.host_version, "d\xC3\xB6tcal \xE2\x9C\x93");

    /* Re-keying: a 32-byte key 00..1F with a 32-byte tag of 0xA5 bytes. */
    g = &cases[n++];
    g->file = "provision_key.bin";
    g->seq = 10;
    g->msg.type = DC_MSG_PROVISION_KEY;
    g->msg.u.provision_key.key_len = 32;
    for (int i = 0; i < 32; i++)
        g->msg.u.provision_key.key[i] = (uint8_t)i;
    g->msg.u.provision_key.auth_tag_len = 32;
    memset(g->msg.u.provision_key.auth_tag, 0xA5, 32);

    /* The host's default preview over USB: 640 px, 4096-byte chunks, 5 a second. */
    g = &cases[n++];
    g->file = "preview.bin";
    g->seq = 11;
    g->msg.type = DC_MSG_PREVIEW;
    g->msg.u.preview.max_width = 640;
    g->msg.u.preview.max_chunk = 4096;
    g->msg.u.preview.max_rate_mfps = 5000;

    /* Its last chunk: bytes 37 i + 11 (mod 256), zeros among them. */
    g = &cases[n++];
    g->file = "preview_chunk.bin";
    g->seq = 0xBEF1;
    g->msg.type = DC_MSG_PREVIEW_CHUNK;
    dc_msg_preview_chunk *pc = &g->msg.u.preview_chunk;
    pc->frame_id = 123456;
    pc->width = 518;
    pc->height = 388;
    pc->scale = 5;
    pc->offset = 518u * 388u - GOLDEN_PREVIEW_DATA;
    pc->length = GOLDEN_PREVIEW_DATA;
    for (int i = 0; i < GOLDEN_PREVIEW_DATA; i++)
        golden_preview_data[i] = (uint8_t)(37 * i + 11);
    pc->data = golden_preview_data;
}

/* Largest vector file; every golden frame and the record fit. */
#define GOLDEN_MAX_VECTOR 8192

/* The whole frame (both delimiters) a golden message must produce; 0 when
 * the encoder refuses it or it does not fit in cap. */
static inline size_t golden_frame(const golden_case *g, uint8_t *out, size_t cap)
{
    static uint8_t payload[GOLDEN_MAX_VECTOR];
    size_t n = 0, w = 0;
    if (dc_wire_encode(&g->msg, payload, sizeof payload, &n) != DC_WIRE_OK)
        return 0;
    if (dc_frame_encode(g->msg.type, g->seq, payload, n, out, cap, &w) != DC_FRAME_OK)
        return 0;
    return w;
}

#endif
