/* Previews in the camera app over fake HAL parts (PROTOCOL.md 3.7): off
 * unless asked for, the size the request allows, chunks that reassemble to
 * exactly the downscaled frame, the rate honoured by frame counts on the
 * fake clock, dropping on a slow link, DOTS and answers never held back,
 * and bad requests refused with a NAK code. */
#include "tests/c/test_util.h"

#include "common/frame.h"
#include "common/wire.h"
#include "firmware/app/app.h"

/* Odd sizes: boxes leave columns and rows over at the right and bottom. */
#define CAM_W 203
#define CAM_H 151

#include "tests/c/app/fake_hal.h"
#include "tests/c/app/preview_host.h"

/* Every frame different and no frame smooth, so a preview of the wrong
 * frame, a shifted box or a wrong rounding shows. */
static void paint(uint8_t *px, uint32_t sequence)
{
    uint32_t s = sequence * 2654435761u + 12345u;
    for (size_t i = 0; i < (size_t)CAM_W * CAM_H; i++) {
        s ^= s << 13;
        s ^= s >> 17;
        s ^= s << 5;
        px[i] = (uint8_t)(s >> 24);
    }
}

static int setup(void **state)
{
    (void)state;
    host_start_app("PREVIEW-1", paint);
    return 0;
}

/* The smallest integer factor that fits the width in the limit and the
 * height in 1024, found by counting up. */
static int expected_scale(int width_limit)
{
    int f = 1;
    while (CAM_W / f > width_limit || CAM_H / f > DC_PREVIEW_MAX_HEIGHT)
        f++;
    return f;
}

static void expect_preview_is_its_frame(const host_preview *p)
{
    static uint8_t frame[CAM_W * CAM_H], want[CAM_W * CAM_H];
    paint(frame, p->frame_id);
    reference_downscale(frame, CAM_W, p->scale, p->width, p->height, want);
    assert_memory_equal(p->pixels, want, (size_t)p->width * p->height);
}

static void stream_until_previews(int n, int max_steps)
{
    for (int k = 0; k < max_steps && H.n_complete < n; k++)
        run(1);
    assert_true(H.n_complete >= n);
}

static void expect_nak(uint16_t seq, uint16_t code, const char *text)
{
    dc_msg a = answer_to(seq);
    assert_int_equal(a.type, DC_MSG_NAK);
    assert_int_equal(a.u.nak.acked_type, DC_MSG_PREVIEW);
    assert_int_equal(a.u.nak.code, code);
    if (text != NULL)
        assert_non_null(strstr(a.u.nak.text.text, text));
}

/* ---- tests -------------------------------------------------------------------------- */

static void test_off_unless_asked(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    run(300);
    assert_true(H.dots > 20);
    assert_int_equal(H.chunks, 0);
    /* The preview's memory is part of the one block, sized at start-up. */
    const uint8_t *lo = MEM, *hi = MEM + dc_app_memory_bytes(CAM_W, CAM_H);
    assert_true(APP.preview.pixels >= lo && APP.preview.pixels + APP.preview.pixels_cap <= hi);
    assert_true(APP.preview.pixels_cap >= (size_t)CAM_W * CAM_H);
}

static void test_size_follows_the_width_limit(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    const int limits[] = {16, 17, 50, 67, 68, 101, 202, 203, 640, 1024};
    for (size_t i = 0; i < sizeof limits / sizeof limits[0]; i++) {
        int f = expected_scale(limits[i]);
        int w = CAM_W / f, h = CAM_H / f;
        assert_true(w <= limits[i]);
        dc_msg a = answer_to(request_preview((uint16_t)limits[i], 4096, 10000));
        assert_int_equal(a.type, DC_MSG_ACK);
        assert_int_equal(a.u.ack.value, (uint32_t)w | ((uint32_t)h << 16));
        int before = H.n_done;
        stream_until_previews(H.n_complete + 2, 400);
        const host_preview *p = &H.done[H.n_done - 1];
        assert_true(H.n_done > before);
        assert_int_equal(p->scale, f);
        assert_int_equal(p->width, w);
        assert_int_equal(p->height, h);
        expect_preview_is_its_frame(p);
        if (H.n_done > HOST_MAX_PREVIEWS - 4)
            H.n_done = 0;
    }
}

static void test_chunks_reassemble_to_the_downscaled_frame(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    const uint16_t chunks[] = {64, 100, 1000, 4096};
    const uint16_t widths[] = {203, 67, 101, 40};
    for (size_t i = 0; i < 4; i++) {
        answer_to(request_preview(widths[i], chunks[i], 10000));
        int first_ev = H.n_ev;
        H.n_done = 0;
        H.max_chunk_seen = 0;
        stream_until_previews(H.n_complete + 4, 2000);
        assert_true(H.max_chunk_seen <= chunks[i]);
        for (int k = 0; k < H.n_done; k++)
            expect_preview_is_its_frame(&H.done[k]);
        /* Whole chunks of max_chunk bytes, only a frame's last one shorter. */
        int f = expected_scale(widths[i]);
        uint32_t total = (uint32_t)(CAM_W / f) * (uint32_t)(CAM_H / f);
        for (int k = first_ev; k < H.n_ev; k++) {
            const host_event *e = &H.ev[k];
            if (e->type == DC_MSG_PREVIEW_CHUNK && e->offset + e->length < total)
                assert_int_equal(e->length, chunks[i]);
        }
    }
    assert_int_equal(H.n_broken, 0); /* a fast link drops nothing */
}

/* Frames come at 10 fps on the fake clock; previews at most at the rate. */
static void count_previews(uint32_t rate_mfps, int *frames, int *previews)
{
    answer_to(request_preview(101, 4096, rate_mfps));
    int first = H.n_ev;
    run(2000); /* 40 s of the fake clock: 400 frames */
    *frames = *previews = 0;
    for (int k = first; k < H.n_ev; k++) {
        *frames += H.ev[k].type == DC_MSG_DOTS;
        *previews += H.ev[k].type == DC_MSG_PREVIEW_CHUNK && H.ev[k].offset == 0;
    }
}

static void test_rate_is_honoured(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    int frames, previews;
    count_previews(2000, &frames, &previews); /* one per 5 frames */
    assert_true(frames > 300);
    assert_true(previews * 5 <= frames + 5 && previews * 5 >= frames - 5);
    count_previews(3333, &frames, &previews); /* one per 3 frames */
    assert_true(previews * 3 <= frames + 3 && previews * 3 >= frames - 3);
    count_previews(10000, &frames, &previews); /* as fast as frames come */
    assert_true(previews >= frames - 1 && previews <= frames);
    count_previews(1, &frames, &previews); /* one per 1000 s: just the first */
    assert_int_equal(previews, 1);
}

/* A camera slower than its sensor (150 ms a frame, sensor at 10 fps) has a frame due at
 * every pass and never waits for one; the link still gets its slice of each frame, so
 * every preview finishes, and detection is slowed by 1/16 of the period at most. */
static void test_a_camera_behind_its_sensor_still_sends_whole_previews(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    answer_to(request_preview(1024, 4096, 10000)); /* every frame's preview: 30 653 bytes */
    F.capture_us = 150000;
    F.accept = 40000; /* what the host takes while the app waits once */
    run(3);
    uint64_t t0 = F.now;
    uint32_t frames0 = APP.n.frames;
    int complete0 = H.n_complete;
    H.n_done = 0;
    run(200);
    uint32_t frames = APP.n.frames - frames0;
    assert_true(frames >= 190);
    assert_true(H.n_complete - complete0 + 2 >= (int)frames);
    assert_true((F.now - t0) / frames <= 150000u + 100000u / 16u);
    for (int k = 0; k < H.n_done; k++)
        expect_preview_is_its_frame(&H.done[k]);
}

static void test_slow_link_drops_previews_not_dots(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    run(5);
    answer_to(request_preview(1024, 4096, 10000)); /* 203 x 151 = 30 653 bytes, 10 a second */
    F.accept = 3000; /* per wait of at most 20 ms: ~15 KB per frame */
    uint32_t frames_before = APP.n.frames;
    int dots_before = H.dots;
    run(3000);
    uint32_t frames = APP.n.frames - frames_before;
    assert_true(frames > 100);
    assert_true(APP.preview.dropped > frames / 2); /* each preview outrun by the next */
    assert_true(H.n_broken > 0);
    assert_int_equal(H.warn_logs, 1); /* said once */
    assert_non_null(strstr(H.last_log.u.log.text.text, "smaller or slower"));
    /* Every frame's DOTS still went out: none replaced, none dropped. */
    dc_msg_stats s;
    dc_app_fill_stats(&APP, &s);
    assert_int_equal(s.dropped, 0);
    assert_true((uint32_t)(H.dots - dots_before) + 2 >= frames);
    for (int k = 0; k < H.n_done; k++)
        expect_preview_is_its_frame(&H.done[k]);

    /* A slower rate fits the same link: whole previews again. */
    H.n_done = 0;
    int complete = H.n_complete;
    answer_to(request_preview(1024, 4096, 2000));
    run(3000);
    assert_true(H.n_complete > complete + 5);
    for (int k = 0; k < H.n_done; k++)
        expect_preview_is_its_frame(&H.done[k]);
}

/* The same run with and without previews: the same DOTS, each before its
 * frame's preview. */
static void test_dots_unchanged_and_first(void **state)
{
    (void)state;
    static uint32_t ids_off[1000];
    int n_off = 0;
    for (int pass = 0; pass < 2; pass++) {
        setup(NULL);
        set_target("dots:8x6:24");
        start_stream(DC_STREAM_FREE_RUN, 0);
        if (pass == 1)
            request_preview(101, 512, 10000);
        run(1500);
        int n = 0;
        for (int k = 0; k < H.n_ev; k++) {
            const host_event *e = &H.ev[k];
            if (e->type == DC_MSG_DOTS) {
                if (pass == 0)
                    ids_off[n_off++] = e->frame_id;
                else
                    assert_int_equal(e->frame_id, ids_off[n]);
                n++;
            } else if (e->type == DC_MSG_PREVIEW_CHUNK && e->offset == 0) {
                /* Its frame's DOTS came before, and was the latest. */
                int j = k - 1;
                while (j >= 0 && H.ev[j].type != DC_MSG_DOTS)
                    j--;
                assert_true(j >= 0);
                assert_int_equal(H.ev[j].frame_id, e->frame_id);
            }
        }
        if (pass == 1) {
            assert_int_equal(n, n_off);
            assert_true(H.n_complete > 100);
        }
        teardown(NULL);
    }
    setup(NULL);
}

/* An answer waits at most for the rest of one chunk already on the wire. */
static void test_answers_go_before_chunks(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    answer_to(request_preview(1024, 1000, 10000));
    F.accept = 2500;
    int tried = 0;
    for (int round = 0; round < 20; round++) {
        /* Until a chunk is part way out and more of the preview is to come. */
        for (int k = 0; k < 200 && !(APP.out.chunk_sent > 0 && APP.preview.sending); k++)
            run(1);
        assert_true(APP.out.chunk_sent > 0 && APP.preview.sending);
        int mark = H.n_ev;
        uint16_t seq = host_send_empty(DC_MSG_GET_STATS);
        for (int k = 0; k < 5 && H.last_seq != seq; k++)
            run(1);
        assert_int_equal(H.last_seq, seq);
        int chunks_before = 0, k = mark;
        while (k < H.n_ev && !(H.ev[k].type == DC_MSG_STATS && H.ev[k].seq == seq))
            chunks_before += H.ev[k++].type == DC_MSG_PREVIEW_CHUNK;
        assert_true(k < H.n_ev);
        assert_true(chunks_before <= 1);
        tried++;
        run(7); /* somewhere else in the next preview */
    }
    assert_int_equal(tried, 20);
}

static void test_bad_requests_are_refused(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    struct {
        uint16_t width, chunk;
        uint32_t rate;
        const char *text;
    } bad[] = {
        {1025, 4096, 5000, "max_width"}, {15, 4096, 5000, "max_width"},    {640, 63, 5000, "max_chunk"},
        {640, 4097, 5000, "max_chunk"},  {640, 4096, 0, "max_rate_mfps"}, {640, 4096, 10001, "max_rate_mfps"},
        {0, 0, 5000, "off"},             {0, 64, 0, "off"},               {65535, 65535, 0xFFFFFFFFu, "max_width"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        uint8_t p[8];
        dc_put_u16le(p, bad[i].width);
        dc_put_u16le(p + 2, bad[i].chunk);
        dc_put_u32le(p + 4, bad[i].rate);
        expect_nak(host_send_payload(DC_MSG_PREVIEW, p, sizeof p), DC_NAK_BAD_PREVIEW, bad[i].text);
    }
    const uint8_t good[9] = {0x80, 2, 0, 16, 0x88, 0x13, 0, 0, 0}; /* 640, 4096, 5000 */
    expect_nak(host_send_payload(DC_MSG_PREVIEW, good, 7), DC_NAK_BAD_FRAME, NULL);
    expect_nak(host_send_payload(DC_MSG_PREVIEW, good, 9), DC_NAK_BAD_FRAME, NULL);
    run(200);
    assert_int_equal(H.chunks, 0); /* still off */

    /* A refusal leaves a running preview as it was. */
    dc_msg a = answer_to(host_send_payload(DC_MSG_PREVIEW, good, 8));
    assert_int_equal(a.type, DC_MSG_ACK);
    uint8_t p[8] = {0x00, 0x08, 0, 16, 0x88, 0x13, 0, 0}; /* 2048 px */
    expect_nak(host_send_payload(DC_MSG_PREVIEW, p, sizeof p), DC_NAK_BAD_PREVIEW, "2048");
    H.n_done = 0;
    stream_until_previews(H.n_complete + 3, 600);
    assert_int_equal(H.done[H.n_done - 1].width, CAM_W); /* 640 px allowed the whole width */
}

static void test_off_stops_chunks_after_its_ack(void **state)
{
    (void)state;
    set_target("dots:8x6:24");
    start_stream(DC_STREAM_FREE_RUN, 0);
    answer_to(request_preview(1024, 700, 10000));
    F.accept = 5000;
    for (int k = 0; k < 200 && !(APP.out.chunk_sent > 0 && APP.preview.sending); k++)
        run(1);
    assert_true(APP.preview.sending);
    uint16_t seq = request_preview(0, 0, 0);
    run(200);
    int k = 0;
    while (k < H.n_ev && !(H.ev[k].type == DC_MSG_ACK && H.ev[k].seq == seq))
        k++;
    assert_true(k < H.n_ev);
    int dots_after = 0;
    for (k++; k < H.n_ev; k++) {
        assert_int_not_equal(H.ev[k].type, DC_MSG_PREVIEW_CHUNK);
        dots_after += H.ev[k].type == DC_MSG_DOTS;
    }
    assert_true(dots_after > 10);
    assert_true(H.logs >= 1);
    assert_non_null(strstr(H.last_log.u.log.text.text, "off"));
    assert_int_equal(H.last_log.u.log.level, DC_LOG_INFO);
}

DC_TEST_MAIN(
    cmocka_unit_test_setup_teardown(test_off_unless_asked, setup, teardown),
    cmocka_unit_test_setup_teardown(test_size_follows_the_width_limit, setup, teardown),
    cmocka_unit_test_setup_teardown(test_chunks_reassemble_to_the_downscaled_frame, setup, teardown),
    cmocka_unit_test_setup_teardown(test_rate_is_honoured, setup, teardown),
    cmocka_unit_test_setup_teardown(test_a_camera_behind_its_sensor_still_sends_whole_previews, setup, teardown),
    cmocka_unit_test_setup_teardown(test_slow_link_drops_previews_not_dots, setup, teardown),
    cmocka_unit_test_setup_teardown(test_dots_unchanged_and_first, setup, teardown),
    cmocka_unit_test_setup_teardown(test_answers_go_before_chunks, setup, teardown),
    cmocka_unit_test_setup_teardown(test_bad_requests_are_refused, setup, teardown),
    cmocka_unit_test_setup_teardown(test_off_stops_chunks_after_its_ack, setup, teardown))
