/* The camera's state machine over fake HAL parts: every command's answer,
 * and the link troubles it must survive (garbage, a host that never reads,
 * a host that goes away and comes back) while detection goes on. */
#include "tests/c/test_util.h"

#include "common/calib.h"
#include "common/frame.h"
#include "common/wire.h"
#include "firmware/app/app.h"

#define CAM_W 160
#define CAM_H 120

#include "tests/c/app/fake_hal.h"
#include "tests/c/calib_fixture.h"

static void start_app(void)
{
    fake_start_app("TEST-7", 0);
}

static int setup(void **state)
{
    (void)state;
    memset(&F, 0, sizeof F);
    memset(F.pixels, 128, sizeof F.pixels);
    F.accept = F.budget = 1u << 20;
    F.calib.slot = 1;
    start_app();
    return 0;
}

/* ---- host side -------------------------------------------------------------------- */
typedef struct {
    int count;
    int dots;
    int logs;
    dc_msg log; /* the first LOG */
    uint32_t last_frame_id;
    dc_msg last;         /* last non-DOTS answer */
    uint16_t last_seq;
    uint8_t calib[DC_CALIB_MAX_SIZE];
    size_t calib_len;
} answers;

static void take_answer(void *ctx, const dc_frame *f, dc_msg *m)
{
    answers *a = ctx;
    a->count++;
    if (f->type == DC_MSG_DOTS) {
        assert_true(m->u.dots.frame_id > a->last_frame_id); /* rising, gaps allowed */
        a->last_frame_id = m->u.dots.frame_id;
        a->dots++;
    } else if (f->type == DC_MSG_LOG) {
        if (a->logs++ == 0)
            a->log = *m;
    } else {
        a->last = *m;
        a->last_seq = f->seq;
        if (f->type == DC_MSG_CALIB) {
            memcpy(a->calib, m->u.calib.record, m->u.calib.record_len);
            a->calib_len = m->u.calib.record_len;
        }
    }
}

/* Decodes everything the app wrote since the last call. */
static void host_read(answers *a)
{
    static uint8_t buf[DC_FRAME_DECODED_SIZE(DC_FRAME_MAX_PAYLOAD)];
    dc_frame_decoder d;
    dc_frame_decoder_init(&d, buf, sizeof buf);
    memset(a, 0, sizeof *a);
    fake_host_read(&d, take_answer, a);
}

static void run(int steps)
{
    for (int k = 0; k < steps; k++)
        dc_app_step(&APP);
}

static void expect_nak(uint8_t type, uint16_t code)
{
    answers a;
    run(2);
    host_read(&a);
    assert_int_equal(a.last.type, DC_MSG_NAK);
    assert_int_equal(a.last.u.nak.acked_type, type);
    assert_int_equal(a.last.u.nak.code, code);
    assert_true(a.last.u.nak.text.len > 0);
}

static size_t make_record(uint8_t *out, uint32_t sequence, const char *serial, uint16_t w, uint16_t h)
{
    dc_calib c = dc_test_calib(sequence, serial, w, h, 200, 201, 80, 60);
    c.dist[0] = -((int64_t)1 << 44) * (int64_t)sequence; /* differs per sequence */
    size_t n = 0;
    assert_int_equal(dc_calib_encode(&c, out, DC_CALIB_MAX_SIZE, &n), DC_CALIB_OK);
    return n;
}

static uint16_t write_calib(const uint8_t *rec, size_t n)
{
    dc_msg m;
    memset(&m, 0, sizeof m);
    m.type = DC_MSG_WRITE_CALIB;
    m.u.calib.record = rec;
    m.u.calib.record_len = (uint32_t)n;
    return host_send(&m);
}

/* ---- tests --------------------------------------------------------------------------- */
static void test_hello_answers_info(void **state)
{
    (void)state;
    uint16_t seq = host_send_empty(DC_MSG_HELLO);
    (void)seq;
    answers a;
    run(1);
    host_read(&a);
    /* HELLO needs a host_version string; the empty one is still valid. */
    assert_int_equal(a.last.type, DC_MSG_INFO);
    assert_int_equal(a.last_seq, F.host_seq);
    assert_string_equal(a.last.u.info.serial.text, "TEST-7");
    assert_string_equal(a.last.u.info.sensor.text, "fake-sensor");
    assert_int_equal(a.last.u.info.width, CAM_W);
    assert_int_equal(a.last.u.info.height, CAM_H);
    assert_int_equal(a.last.u.info.calib_present, 0);
    assert_int_equal(a.last.u.info.max_rate_mfps, 10000);
}

static void test_stream_needs_target_and_valid_spec(void **state)
{
    (void)state;
    start_stream(DC_STREAM_FREE_RUN, 0);
    expect_nak(DC_MSG_START_STREAM, DC_NAK_NO_TARGET);
    /* A spec the wire decoder refuses: the NAK carries the parser's text. */
    uint8_t payload[] = {8, 'd', 'o', 't', 's', ':', '9', 'x', ':'};
    size_t w = 0;
    assert_int_equal(dc_frame_encode(DC_MSG_SET_TARGET, 77, payload, sizeof payload, F.in + F.in_len,
                                     sizeof F.in - F.in_len, &w),
                     DC_FRAME_OK);
    F.in_len += w;
    expect_nak(DC_MSG_SET_TARGET, DC_NAK_BAD_TARGET);
    /* Camera-to-host messages are not commands. */
    host_send_empty(DC_MSG_GET_STATS);
    run(1);
    answers a;
    host_read(&a);
    assert_int_equal(a.last.type, DC_MSG_STATS);
    assert_int_equal(a.last.u.stats.frames, 0);
}

static void test_free_run_streams_dots(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 5000); /* 5 fps: a frame every 200 ms */
    uint64_t t0 = F.now;
    run(400);
    answers a;
    host_read(&a);
    assert_true(a.dots >= 5);
    uint64_t elapsed = F.now - t0;
    /* The rate limit holds: no more frames than the elapsed time allows. */
    assert_true((uint64_t)a.dots <= elapsed / 200000u + 1u);
    host_send_empty(DC_MSG_STOP_STREAM);
    run(2);
    host_read(&a);
    uint32_t frames = APP.n.frames;
    run(50);
    assert_int_equal(APP.n.frames, frames); /* stopped */
}

/* A camera that fails mid-stream: the host gets one error LOG with the
 * camera's reason (not one per frame) and no DOTS meanwhile; when frames come
 * back it is told so and the DOTS go on. */
static void test_camera_failing_mid_stream_is_reported_once(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 10000);
    run(100);
    answers a;
    host_read(&a);
    assert_true(a.dots > 0);
    assert_int_equal(a.logs, 0);
    F.capture_fails = 1;
    F.capture_why = "camera imx708 disconnected (cable, power or its driver)";
    run(400);
    host_read(&a);
    assert_int_equal(a.dots, 0);
    assert_int_equal(a.logs, 1);
    assert_int_equal(a.log.u.log.level, DC_LOG_ERROR);
    assert_string_equal(a.log.u.log.text.text, "camera: camera imx708 disconnected (cable, power or its driver)");
    uint32_t failed = APP.n.capture_errors;
    assert_true(failed > 10);
    F.capture_fails = 0;
    run(100);
    host_read(&a);
    assert_true(a.dots > 0);
    assert_int_equal(a.logs, 1);
    assert_int_equal(a.log.u.log.level, DC_LOG_INFO);
    char want[80];
    snprintf(want, sizeof want, "camera: frames again after %lu failed captures", (unsigned long)failed);
    assert_string_equal(a.log.u.log.text.text, want);
    /* A camera with no reason of its own still says that it failed; a new
     * stream hears of a failure that goes on. */
    F.capture_fails = 1;
    F.capture_why = NULL;
    run(50);
    host_read(&a);
    assert_int_equal(a.logs, 1);
    assert_string_equal(a.log.u.log.text.text, "camera: capture failed");
    start_stream(DC_STREAM_FREE_RUN, 10000);
    run(50);
    host_read(&a);
    assert_int_equal(a.logs, 1);
    assert_string_equal(a.log.u.log.text.text, "camera: capture failed");
}

static void test_host_never_reads(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    run(3);
    answers a;
    host_read(&a);
    F.accept = 0; /* the host stops reading; the link takes nothing */
    uint32_t before = APP.n.frames;
    run(300);
    assert_true(APP.n.frames > before + 20); /* detection went on */
    dc_msg_stats s;
    dc_app_fill_stats(&APP, &s);
    assert_true(s.dropped >= APP.n.frames - before - 2); /* all but the queued ones dropped */
    /* The host comes back: it gets whole frames and its STATS answer. */
    F.accept = 1u << 20;
    host_send_empty(DC_MSG_GET_STATS);
    run(3);
    host_read(&a);
    assert_int_equal(a.last.type, DC_MSG_STATS);
    assert_true(a.last.u.stats.frames > before + 20);
    assert_true(a.last.u.stats.dropped > 0);
}

static void test_slow_host_gets_whole_frames(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    F.accept = 7; /* a trickle: frames must still arrive whole and in order */
    run(400);
    F.accept = 1u << 20;
    run(5);
    answers a;
    host_read(&a); /* asserts every frame decodes */
    assert_true(a.dots >= 2);
    dc_msg_stats s;
    dc_app_fill_stats(&APP, &s);
    assert_true(s.dropped > 0);
    assert_true(s.link.crc_errors == 0);
}

static void test_garbage_and_reconnect(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    run(5);
    /* Line noise, a cut frame, and a frame with a bad CRC. */
    const uint8_t noise[] = {0x13, 0x37, 0x00, 0xff, 0xfe, 0x01, 0x02, 0x00, 0x05, 0x01, 0x04, 0x11, 0x22};
    memcpy(F.in + F.in_len, noise, sizeof noise);
    F.in_len += sizeof noise;
    size_t w = 0;
    assert_int_equal(dc_frame_encode(DC_MSG_GET_STATS, 5, NULL, 0, F.in + F.in_len, sizeof F.in - F.in_len, &w), 0);
    F.in[F.in_len + 3] ^= 0x40; /* corrupt inside the frame */
    F.in_len += w;
    uint32_t before = APP.n.frames;
    run(100);
    /* The host goes away mid-stream: writes fail for a while. */
    F.fail_writes = 1;
    run(100);
    F.fail_writes = 0;
    answers a;
    host_read(&a);
    host_send_empty(DC_MSG_HELLO);
    host_send_empty(DC_MSG_GET_STATS);
    run(20);
    host_read(&a);
    assert_int_equal(a.last.type, DC_MSG_STATS);
    const dc_frame_stats *l = &a.last.u.stats.link;
    assert_true(l->cobs_errors + l->crc_errors + l->too_short + l->bad_length >= 2);
    assert_true(a.last.u.stats.frames > before + 20); /* 10 fps over 200 passes of >= 20 ms */
    assert_true(a.dots >= 1); /* DOTS flow again after the reconnect */
}

static void test_trigger_and_single_modes(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_TRIGGER, 0);
    run(20);
    assert_int_equal(APP.n.frames, 0); /* no edge, no frame */
    F.edges += 3;
    run(20);
    assert_int_equal(APP.n.frames, 1); /* one detection; the two extra edges were missed */
    dc_msg_stats s;
    dc_app_fill_stats(&APP, &s);
    assert_int_equal(s.dropped, 2);
    host_send_empty(DC_MSG_CAPTURE);
    expect_nak(DC_MSG_CAPTURE, DC_NAK_BAD_STATE);
    start_stream(DC_STREAM_SINGLE, 0);
    run(10);
    assert_int_equal(APP.n.frames, 1);
    host_send_empty(DC_MSG_CAPTURE);
    host_send_empty(DC_MSG_CAPTURE);
    run(10);
    assert_int_equal(APP.n.frames, 3);
}

static void test_write_and_read_calibration(void **state)
{
    (void)state;
    static uint8_t rec[DC_CALIB_MAX_SIZE];
    answers a;
    host_send_empty(DC_MSG_READ_CALIB);
    expect_nak(DC_MSG_READ_CALIB, DC_NAK_NO_CALIB);

    size_t n = make_record(rec, 5, "TEST-7", CAM_W + 1, CAM_H);
    write_calib(rec, n);
    expect_nak(DC_MSG_WRITE_CALIB, DC_NAK_CALIB_MISMATCH);
    n = make_record(rec, 5, "OTHER", CAM_W, CAM_H);
    write_calib(rec, n);
    expect_nak(DC_MSG_WRITE_CALIB, DC_NAK_CALIB_MISMATCH);

    n = make_record(rec, 5, "TEST-7", CAM_W, CAM_H);
    F.wp = 1;
    write_calib(rec, n);
    expect_nak(DC_MSG_WRITE_CALIB, DC_NAK_WRITE_PROTECTED);
    assert_int_equal(F.calib.len, 0); /* store untouched */
    F.wp = 0;

    /* A record with a broken CRC (built by hand: the encoder would refuse
     * it) is refused by the decoder's validation. */
    static uint8_t bad[4 + DC_CALIB_MAX_SIZE + 1];
    bad[0] = (uint8_t)n;
    bad[1] = (uint8_t)(n >> 8);
    bad[2] = (uint8_t)(n >> 16);
    bad[3] = 0;
    memcpy(bad + 4, rec, n);
    bad[4 + 20] ^= 1;
    bad[4 + n] = 0; /* no tag */
    size_t w = 0;
    assert_int_equal(dc_frame_encode(DC_MSG_WRITE_CALIB, 99, bad, n + 5, F.in + F.in_len, sizeof F.in - F.in_len, &w),
                     DC_FRAME_OK);
    F.in_len += w;
    expect_nak(DC_MSG_WRITE_CALIB, DC_NAK_CALIB_INVALID);

    write_calib(rec, n);
    run(2);
    host_read(&a);
    assert_int_equal(a.last.type, DC_MSG_ACK);
    assert_int_equal(a.last.u.ack.value, dc_calib_stored_crc(rec, n));
    assert_int_equal(F.calib.len, n);
    assert_memory_equal(F.calib.data, rec, n);

    host_send_empty(DC_MSG_READ_CALIB);
    run(2);
    host_read(&a);
    assert_int_equal(a.last.type, DC_MSG_CALIB);
    assert_int_equal(a.calib_len, n);
    assert_memory_equal(a.calib, rec, n);

    /* Rollback refused; a newer sequence accepted. */
    static uint8_t older[DC_CALIB_MAX_SIZE];
    size_t n_old = make_record(older, 4, "TEST-7", CAM_W, CAM_H);
    write_calib(older, n_old);
    expect_nak(DC_MSG_WRITE_CALIB, DC_NAK_BAD_STATE);
    size_t n_new = make_record(older, 6, "TEST-7", CAM_W, CAM_H);
    write_calib(older, n_new);
    run(2);
    host_read(&a);
    assert_int_equal(a.last.type, DC_MSG_ACK);

    /* After a restart the stored record is announced by INFO. */
    start_app();
    host_send_empty(DC_MSG_HELLO);
    run(1);
    host_read(&a);
    assert_int_equal(a.last.u.info.calib_present, 1);
    assert_int_equal(a.last.u.info.calib_sequence, 6);
    assert_int_equal(a.last.u.info.calib_crc, dc_calib_stored_crc(older, n_new));
}

DC_TEST_MAIN(
    cmocka_unit_test_setup_teardown(test_hello_answers_info, setup, teardown),
    cmocka_unit_test_setup_teardown(test_stream_needs_target_and_valid_spec, setup, teardown),
    cmocka_unit_test_setup_teardown(test_free_run_streams_dots, setup, teardown),
    cmocka_unit_test_setup_teardown(test_host_never_reads, setup, teardown),
    cmocka_unit_test_setup_teardown(test_slow_host_gets_whole_frames, setup, teardown),
    cmocka_unit_test_setup_teardown(test_garbage_and_reconnect, setup, teardown),
    cmocka_unit_test_setup_teardown(test_camera_failing_mid_stream_is_reported_once, setup, teardown),
    cmocka_unit_test_setup_teardown(test_trigger_and_single_modes, setup, teardown),
    cmocka_unit_test_setup_teardown(test_write_and_read_calibration, setup, teardown))
