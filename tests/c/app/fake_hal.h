/* The in-memory HAL that the app tests run dc_app over. test_app.c and
 * test_station_key.c both drive dc_app through the same fake link, camera,
 * store, clock and gpio, so that HAL lives here once rather than once a test.
 *
 * The including file defines CAM_W and CAM_H (the fake sensor's size) before
 * it includes this header. Everything here is static: each test program gets
 * its own copy of the state F.
 *
 * The link: the app reads what a test has put in F.in; its writes go to
 * F.out, at most F.budget bytes until its next wait, where the host takes
 * F.accept bytes again (0: a host that does not read). fail_writes makes
 * every write fail. Each capture takes 1 ms of the fake clock (F.capture_us,
 * when set); with
 * F.paint set, it draws each frame's pixels from the frame's sequence
 * number (the pixels are F.pixels otherwise). While F.capture_fails is
 * set, captures fail and the camera's last_error says F.capture_why.
 *
 * The stores: F.calib holds the calibration record, F.key the station key
 * (a test passes it as the key store only when it wants one). A store counts
 * its saves, fails them while fail_saves is set, and reports its slot. */
#ifndef DC_TEST_FAKE_HAL_H
#define DC_TEST_FAKE_HAL_H

#include "tests/c/test_util.h"

#include "common/calib.h"
#include "common/frame.h"
#include "common/image.h"
#include "common/wire.h"
#include "firmware/app/app.h"

#if !defined(CAM_W) || !defined(CAM_H)
#error "define CAM_W and CAM_H before including fake_hal.h"
#endif

#define FAKE_OUT_CAP (1u << 20)

typedef struct {
    uint8_t data[DC_CALIB_MAX_SIZE];
    size_t len;
    uint8_t slot; /* reported by load and save */
    int fail_saves;
    int saves;
} blob_store;

static struct {
    uint8_t in[1u << 19];
    size_t in_len, in_pos;
    uint8_t out[FAKE_OUT_CAP];
    size_t out_len;
    size_t accept; /* bytes the host takes between two waits of the app; 0 = not reading */
    size_t budget;
    int fail_writes;
    uint64_t now;
    uint64_t capture_us; /* what a capture costs on the clock; 0 = 1 ms */
    uint8_t pixels[CAM_W * CAM_H];
    uint32_t seq;
    int wp;
    uint32_t edges;
    blob_store calib, key;
    void (*paint)(uint8_t *pixels, uint32_t sequence);
    uint16_t host_seq; /* the host's last frame number */
    int capture_fails;
    const char *capture_why; /* NULL: the camera gives no reason */
} F;

static int32_t link_read(void *ctx, uint8_t *buf, size_t cap)
{
    (void)ctx;
    return dc_test_link_take(F.in, F.in_len, &F.in_pos, buf, cap);
}

static int32_t link_write(void *ctx, const uint8_t *buf, size_t len)
{
    (void)ctx;
    if (F.fail_writes)
        return -1;
    size_t n = len < F.budget ? len : F.budget;
    F.budget -= n;
    if (F.out_len + n > FAKE_OUT_CAP)
        n = FAKE_OUT_CAP - F.out_len;
    memcpy(F.out + F.out_len, buf, n);
    F.out_len += n;
    return (int32_t)n;
}

static void link_wait(void *ctx, uint32_t timeout_us, int want_write)
{
    (void)ctx;
    (void)want_write;
    F.now += timeout_us; /* time passes while the app sleeps, and the host reads */
    F.budget = F.accept;
}

static void cam_info(void *ctx, dc_camera_info *info)
{
    (void)ctx;
    memset(info, 0, sizeof *info);
    info->width = CAM_W;
    info->height = CAM_H;
    info->max_rate_mfps = 10000;
    strcpy(info->sensor, "fake-sensor");
}

static int cam_capture(void *ctx, dc_camera_frame *frame)
{
    (void)ctx;
    F.now += F.capture_us ? F.capture_us : 1000;
    if (F.capture_fails)
        return -1;
    frame->sequence = ++F.seq;
    if (F.paint != NULL)
        F.paint(F.pixels, frame->sequence);
    dc_image_init(&frame->image, CAM_W, CAM_H, CAM_W, F.pixels);
    frame->timestamp_us = F.now;
    return 0;
}

static const char *cam_last_error(void *ctx)
{
    (void)ctx;
    return F.capture_why;
}

static dc_store_status store_load(void *ctx, uint8_t *buf, size_t cap, size_t *len, uint8_t *slot)
{
    blob_store *s = ctx;
    if (s->len == 0)
        return DC_STORE_EMPTY;
    if (s->len > cap)
        return DC_STORE_E_SPACE;
    memcpy(buf, s->data, s->len);
    *len = s->len;
    *slot = s->slot;
    return DC_STORE_OK;
}

static dc_store_status store_save(void *ctx, const uint8_t *rec, size_t len, uint8_t *slot)
{
    blob_store *s = ctx;
    s->saves++;
    if (s->fail_saves)
        return DC_STORE_E_IO;
    memcpy(s->data, rec, len);
    s->len = len;
    *slot = s->slot;
    return DC_STORE_OK;
}

static const char *store_error(void *ctx)
{
    (void)ctx;
    return "fake store failure";
}

static uint64_t clock_now(void *ctx)
{
    (void)ctx;
    return F.now;
}

static uint32_t gpio_edges(void *ctx)
{
    (void)ctx;
    return F.edges;
}

static int gpio_wp(void *ctx)
{
    (void)ctx;
    return F.wp;
}

static dc_app APP;
static uint8_t *MEM;

/* (Re)starts APP over the fake HAL, as a power-up would: the state in F,
 * stores included, stays as it is. */
static void fake_start_app(const char *serial, int with_key_store)
{
    dc_app_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.camera = (dc_camera){NULL, cam_info, cam_capture, cam_last_error};
    cfg.link = (dc_link){NULL, link_read, link_write, link_wait};
    cfg.gpio = (dc_gpio){NULL, gpio_edges, gpio_wp};
    cfg.store = (dc_store){&F.calib, store_load, store_save, store_error};
    if (with_key_store)
        cfg.key_store = (dc_store){&F.key, store_load, store_save, store_error};
    cfg.clock = (dc_clock){NULL, clock_now};
    cfg.serial = serial;
    cfg.board = "bench";
    size_t n = dc_app_memory_bytes(CAM_W, CAM_H);
    free(MEM);
    MEM = malloc(n);
    assert_non_null(MEM);
    char err[128];
    assert_int_equal(dc_app_init(&APP, &cfg, MEM, n, err, sizeof err), 0);
}

static int teardown(void **state)
{
    (void)state;
    free(MEM);
    MEM = NULL;
    return 0;
}

/* The host's sending: frames into F.in, numbered on from F.host_seq; each
 * returns its frame's number. */
static inline uint16_t host_send_payload(uint8_t type, const uint8_t *payload, size_t n)
{
    size_t w = 0;
    F.host_seq++;
    assert_int_equal(dc_frame_encode(type, F.host_seq, payload, n, F.in + F.in_len, sizeof F.in - F.in_len, &w),
                     DC_FRAME_OK);
    F.in_len += w;
    return F.host_seq;
}

static inline uint16_t host_send(const dc_msg *m)
{
    static uint8_t payload[DC_FRAME_MAX_PAYLOAD];
    size_t n = 0;
    assert_int_equal(dc_wire_encode(m, payload, sizeof payload, &n), DC_WIRE_OK);
    return host_send_payload(m->type, payload, n);
}

/* A message of the type with every field zero or empty. */
static inline uint16_t host_send_empty(uint8_t type)
{
    dc_msg m;
    memset(&m, 0, sizeof m);
    m.type = type;
    return host_send(&m);
}

static inline void set_target(const char *spec)
{
    dc_msg m;
    memset(&m, 0, sizeof m);
    m.type = DC_MSG_SET_TARGET;
    m.u.set_target.spec_len = (uint8_t)strlen(spec);
    strcpy(m.u.set_target.spec, spec);
    host_send(&m);
}

static inline void start_stream(uint8_t mode, uint32_t max_rate)
{
    dc_msg m;
    memset(&m, 0, sizeof m);
    m.type = DC_MSG_START_STREAM;
    m.u.start_stream.mode = mode;
    m.u.start_stream.max_rate_mfps = max_rate;
    host_send(&m);
}

/* The host's reading: what the app wrote since the last call, fed through
 * dec (a frame the link cut in two is joined when the test keeps dec across
 * calls); each whole frame must decode, and goes to on_message. */
static inline void fake_host_read(dc_frame_decoder *dec, void (*on_message)(void *ctx, const dc_frame *f, dc_msg *m),
                                  void *ctx)
{
    static dc_wire_dot dots[DC_TARGET_MAX_DOTS];
    size_t off = 0;
    while (off < F.out_len) {
        dc_frame f;
        int got = 0;
        off += dc_frame_decoder_feed(dec, F.out + off, F.out_len - off, &f, &got);
        if (!got)
            continue;
        dc_msg m;
        memset(&m, 0, sizeof m);
        m.u.dots.dots = dots;
        m.u.dots.dots_cap = DC_TARGET_MAX_DOTS;
        assert_int_equal(dc_wire_decode(f.type, f.payload, f.payload_len, &m), DC_WIRE_OK);
        on_message(ctx, &f, &m);
    }
    F.out_len = 0;
}

#endif
