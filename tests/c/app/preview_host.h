/* The host's side of the preview tests: sends commands into the fake link
 * and reads what the app wrote with one decoder kept across reads (so a
 * frame the link cut in two is joined again), recording every frame in
 * order and reassembling previews by PROTOCOL.md 3.7's rule: a chunk at
 * offset 0 starts a frame, a chunk at the expected offset continues it,
 * anything else drops the frame in progress.
 *
 * Include after fake_hal.h (it needs F, APP, CAM_W and CAM_H). */
#ifndef DC_TEST_PREVIEW_HOST_H
#define DC_TEST_PREVIEW_HOST_H

#include "common/bytes.h"

#define HOST_MAX_EVENTS 20000
#ifndef HOST_MAX_PREVIEWS
#define HOST_MAX_PREVIEWS 48 /* whole previews kept; a test with a big sensor keeps fewer */
#endif

typedef struct {
    uint8_t type;
    uint16_t seq;
    uint32_t frame_id; /* DOTS and PREVIEW_CHUNK */
    uint32_t offset;   /* PREVIEW_CHUNK */
    uint16_t length;   /* PREVIEW_CHUNK */
    uint64_t timestamp_us; /* DOTS */
} host_event;

typedef struct {
    uint32_t frame_id;
    uint16_t width, height, scale;
    uint8_t pixels[CAM_W * CAM_H];
} host_preview;

static struct {
    dc_frame_decoder dec;
    uint8_t buf[DC_FRAME_DECODED_SIZE(DC_FRAME_MAX_PAYLOAD)];
    host_event ev[HOST_MAX_EVENTS];
    int n_ev;
    dc_msg last;      /* the last answer (not DOTS, PREVIEW_CHUNK or LOG) */
    uint16_t last_seq;
    dc_msg last_log;
    int logs, warn_logs;
    int dots, chunks;
    uint16_t max_chunk_seen;
    /* reassembly */
    int assembling;
    host_preview cur;
    uint32_t next_offset;
    host_preview done[HOST_MAX_PREVIEWS];
    int n_done;      /* whole previews kept (the first HOST_MAX_PREVIEWS) */
    int n_complete;  /* whole previews seen */
    int n_broken;    /* frames whose chunks stopped short or skipped */
} H;

static inline void host_reset(void)
{
    memset(&H, 0, sizeof H);
    dc_frame_decoder_init(&H.dec, H.buf, sizeof H.buf);
}

/* A fresh app whose camera draws each frame with paint, over a link that
 * takes everything at once, and a host that has read nothing yet. */
static inline void host_start_app(const char *serial, void (*paint)(uint8_t *pixels, uint32_t sequence))
{
    memset(&F, 0, sizeof F);
    F.paint = paint;
    F.accept = F.budget = 1u << 20;
    fake_start_app(serial, 0);
    host_reset();
}

static inline uint16_t request_preview(uint16_t width, uint16_t chunk, uint32_t rate_mfps)
{
    dc_msg m;
    memset(&m, 0, sizeof m);
    m.type = DC_MSG_PREVIEW;
    m.u.preview.max_width = width;
    m.u.preview.max_chunk = chunk;
    m.u.preview.max_rate_mfps = rate_mfps;
    return host_send(&m);
}

static inline void host_chunk(const dc_msg_preview_chunk *c)
{
    if (c->length > H.max_chunk_seen)
        H.max_chunk_seen = c->length;
    host_preview *p = &H.cur;
    int continues = H.assembling && c->frame_id == p->frame_id && c->width == p->width && c->height == p->height &&
                    c->scale == p->scale && c->offset == H.next_offset;
    if (!continues) {
        if (H.assembling)
            H.n_broken++;
        H.assembling = 0;
        if (c->offset != 0)
            return;
        H.assembling = 1;
        p->frame_id = c->frame_id;
        p->width = c->width;
        p->height = c->height;
        p->scale = c->scale;
    }
    assert_true((size_t)c->offset + c->length <= sizeof p->pixels);
    memcpy(p->pixels + c->offset, c->data, c->length);
    H.next_offset = c->offset + c->length;
    if (H.next_offset == (uint32_t)c->width * c->height) {
        H.assembling = 0;
        H.n_complete++;
        if (H.n_done < HOST_MAX_PREVIEWS)
            H.done[H.n_done++] = *p;
    }
}

static inline void host_record(void *ctx, const dc_frame *f, dc_msg *m)
{
    (void)ctx;
    assert_true(H.n_ev < HOST_MAX_EVENTS);
    host_event *e = &H.ev[H.n_ev++];
    memset(e, 0, sizeof *e);
    e->type = f->type;
    e->seq = f->seq;
    if (f->type == DC_MSG_DOTS) {
        e->frame_id = m->u.dots.frame_id;
        e->timestamp_us = m->u.dots.timestamp_us;
        H.dots++;
    } else if (f->type == DC_MSG_PREVIEW_CHUNK) {
        e->frame_id = m->u.preview_chunk.frame_id;
        e->offset = m->u.preview_chunk.offset;
        e->length = m->u.preview_chunk.length;
        H.chunks++;
        host_chunk(&m->u.preview_chunk);
    } else if (f->type == DC_MSG_LOG) {
        H.last_log = *m;
        H.logs++;
        H.warn_logs += m->u.log.level == DC_LOG_WARN;
    } else {
        H.last = *m;
        H.last_seq = f->seq;
    }
}

/* Decodes everything the app wrote since the last call; every whole frame
 * must decode. */
static inline void host_read(void)
{
    fake_host_read(&H.dec, host_record, NULL);
    /* Nothing the app wrote was noise. */
    assert_int_equal(H.dec.stats.crc_errors + H.dec.stats.cobs_errors + H.dec.stats.too_short, 0);
}

static inline void run(int steps)
{
    for (int k = 0; k < steps; k++) {
        dc_app_step(&APP);
        host_read();
    }
}

/* Runs until the answer to seq arrives (a few passes at most). */
static inline dc_msg answer_to(uint16_t seq)
{
    for (int k = 0; k < 10; k++) {
        run(1);
        if (H.last_seq == seq && H.last.type != 0)
            return H.last;
    }
    fail_msg("no answer to request %u", (unsigned)seq);
    return H.last;
}

/* The reference box filter, written out pixel by pixel: the rounded mean
 * of the f x f sensor pixels from (f x, f y). */
static inline void reference_downscale(const uint8_t *img, int w_img, int f, int w, int h, uint8_t *out)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            uint64_t sum = 0;
            for (int j = 0; j < f; j++)
                for (int i = 0; i < f; i++)
                    sum += img[(size_t)(f * y + j) * (size_t)w_img + (size_t)(f * x + i)];
            uint64_t area = (uint64_t)f * (uint64_t)f;
            out[y * w + x] = (uint8_t)((2 * sum + area) / (2 * area));
        }
}

#endif
