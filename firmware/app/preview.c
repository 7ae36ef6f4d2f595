/* Previews (common/PROTOCOL.md 3.7): the frames the camera detects on,
 * downscaled by an integer box filter and sent in chunks when the link has
 * nothing more important to carry. Memory: one preview and one chunk
 * frame, carved at start-up for the largest preview the sensor can make. */
#include <stdio.h>
#include <string.h>

#include "common/bytes.h"
#include "firmware/app/app_internal.h"

#define PREVIEW_CHUNK_FRAME_CAP DC_FRAME_MAX_ENCODED(DC_PREVIEW_CHUNK_FIXED_SIZE + DC_PREVIEW_MAX_CHUNK)
/* Pixel bytes queued per pass, so a fast link cannot make one pass long. */
#define PREVIEW_PASS_BUDGET (64u * 1024u)
/* Previews dropped in a row before the camera says the link is too slow. */
#define PREVIEW_DROPS_BEFORE_WARNING 3u

/* The smallest f with size / f <= limit (integer division). */
static uint32_t scale_for(int32_t size, uint32_t limit) { return (uint32_t)size / (limit + 1u) + 1u; }

static uint32_t scale_of(int32_t width, int32_t height, uint32_t max_width)
{
    uint32_t fw = scale_for(width, max_width), fh = scale_for(height, DC_PREVIEW_MAX_HEIGHT);
    return fw > fh ? fw : fh;
}

/* The largest preview: the widest request allowed. */
static size_t largest_preview(int32_t width, int32_t height)
{
    uint32_t f = scale_of(width, height, DC_PREVIEW_MAX_WIDTH);
    return (size_t)((uint32_t)width / f) * ((uint32_t)height / f);
}

static size_t align16(size_t n) { return (n + 15u) & ~(size_t)15u; }

size_t dc_app_preview_bytes(int32_t width, int32_t height)
{
    return align16(largest_preview(width, height)) + align16((size_t)width * sizeof(uint32_t)) +
           align16(PREVIEW_CHUNK_FRAME_CAP);
}

int dc_app_preview_init(dc_app *app, dc_arena *carve)
{
    dc_app_preview *p = &app->preview;
    memset(p, 0, sizeof *p);
    p->pixels_cap = largest_preview(app->cam.width, app->cam.height);
    p->pixels = dc_arena_alloc(carve, p->pixels_cap);
    p->sums = dc_arena_alloc_array(carve, (size_t)app->cam.width, sizeof(uint32_t));
    uint8_t *chunk = dc_arena_alloc(carve, PREVIEW_CHUNK_FRAME_CAP);
    if (p->pixels == NULL || p->sums == NULL || chunk == NULL)
        return -1;
    dc_outbox_set_chunk_buffer(&app->out, chunk, PREVIEW_CHUNK_FRAME_CAP);
    return 0;
}

/* Box filter over f x f: the mean rounded half up. With f <= 512 (widths
 * >= 16 of at most 8192 px) a box sums to at most 512^2 x 255 < 2^32.
 * Whole rows are added first into one sum per sensor column, then each box's
 * f columns: a pass over the frame is then one long, simple loop instead of a
 * short one per box, which on a 5 MP frame is several times faster. */
static void downscale(const dc_image *img, uint32_t f, uint32_t w, uint32_t h, uint32_t *cols, uint8_t *out)
{
    const uint32_t area = f * f, half = area / 2u, span = w * f;
    for (uint32_t y = 0; y < h; y++) {
        const uint8_t *row = dc_image_row(img, (int32_t)(y * f));
        for (uint32_t x = 0; x < span; x++)
            cols[x] = row[x];
        for (uint32_t k = 1; k < f; k++) {
            row = dc_image_row(img, (int32_t)(y * f + k));
            for (uint32_t x = 0; x < span; x++)
                cols[x] += row[x];
        }
        uint8_t *o = out + (size_t)y * w;
        for (uint32_t x = 0; x < w; x++) {
            const uint32_t *c = cols + (size_t)x * f;
            uint32_t sum = 0;
            for (uint32_t j = 0; j < f; j++)
                sum += c[j];
            o[x] = (uint8_t)((sum + half) / area);
        }
    }
}

/* Stops the preview being cut into chunks; a chunk already partly on the
 * wire still goes out whole. Returns 1 when part of it was never sent. */
static int abandon(dc_app *app)
{
    dc_app_preview *p = &app->preview;
    int cancelled = dc_outbox_chunk_cancel(&app->out);
    int cut = p->sending || cancelled;
    p->sending = 0;
    return cut;
}

static void refuse(dc_app *app, const dc_frame *f)
{
    /* DC_WIRE_E_RANGE comes only after all eight bytes were read. */
    const uint8_t *b = f->payload;
    uint32_t width = dc_get_u16le(b), chunk = dc_get_u16le(b + 2), rate = dc_get_u32le(b + 4);
    char text[DC_WIRE_TEXT_MAX + 1];
    if (width == 0)
        snprintf(text, sizeof text, "max_width 0 turns previews off: max_chunk and max_rate_mfps must be 0 too");
    else if (width < DC_PREVIEW_MIN_WIDTH || width > DC_PREVIEW_MAX_WIDTH)
        snprintf(text, sizeof text, "max_width %u px outside %u..%u", (unsigned)width, DC_PREVIEW_MIN_WIDTH,
                 DC_PREVIEW_MAX_WIDTH);
    else if (chunk < DC_PREVIEW_MIN_CHUNK || chunk > DC_PREVIEW_MAX_CHUNK)
        snprintf(text, sizeof text, "max_chunk %u bytes outside %u..%u", (unsigned)chunk, DC_PREVIEW_MIN_CHUNK,
                 DC_PREVIEW_MAX_CHUNK);
    else
        snprintf(text, sizeof text, "max_rate_mfps %u outside 1..%u", (unsigned)rate,
                 (unsigned)DC_PREVIEW_MAX_RATE_MFPS);
    dc_app_send_nak(app, f->type, f->seq, DC_NAK_BAD_PREVIEW, text);
}

void dc_app_answer_preview(dc_app *app, const dc_frame *f, const dc_msg *m, dc_wire_status ws)
{
    dc_app_preview *p = &app->preview;
    if (ws == DC_WIRE_E_RANGE) {
        refuse(app, f);
        return;
    }
    const dc_msg_preview *r = &m->u.preview;
    if (r->max_width == 0) {
        if (p->on) {
            char text[128];
            abandon(app);
            snprintf(text, sizeof text, "preview %ux%u off: %u previews made, %u dropped before they were sent",
                     (unsigned)p->width, (unsigned)p->height, (unsigned)p->made, (unsigned)p->dropped);
            dc_app_send_log(app, DC_LOG_INFO, text);
        }
        p->on = 0;
        dc_app_send_ack(app, f->type, f->seq, 0);
        return;
    }
    uint32_t scale = scale_of(app->cam.width, app->cam.height, r->max_width);
    uint32_t w = (uint32_t)app->cam.width / scale, h = (uint32_t)app->cam.height / scale;
    if (w < 1 || h < 1 || (size_t)w * h > p->pixels_cap) {
        char text[128];
        snprintf(text, sizeof text, "a %dx%d sensor has no preview at most %u px wide", (int)app->cam.width,
                 (int)app->cam.height, (unsigned)r->max_width);
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_BAD_PREVIEW, text);
        return;
    }
    abandon(app); /* a new request replaces the old one at once */
    p->on = 1;
    p->max_chunk = r->max_chunk;
    p->scale = (uint16_t)scale;
    p->width = (uint16_t)w;
    p->height = (uint16_t)h;
    p->period_us = 1000000000ull / r->max_rate_mfps;
    p->next_due_us = dc_app_now_us(app);
    p->dropped_in_row = 0;
    p->warned = 0;
    p->made = p->dropped = 0;
    dc_app_send_ack(app, f->type, f->seq, w | (h << 16));
}

void dc_app_preview_frame(dc_app *app, const dc_image *img, uint32_t frame_id, uint64_t t_us)
{
    dc_app_preview *p = &app->preview;
    if (!p->on || t_us < p->next_due_us)
        return;
    /* Keep the cadence, as frames do: never faster than the rate on average. */
    p->next_due_us += p->period_us;
    if (p->next_due_us < t_us)
        p->next_due_us = t_us;
    if (!dc_image_valid(img) || img->width < (int32_t)p->width * p->scale ||
        img->height < (int32_t)p->height * p->scale)
        return;
    if (abandon(app)) {
        /* Dropped, never queued: the host gets the newest frame or nothing. */
        p->dropped++;
        p->dropped_in_row++;
        if (p->dropped_in_row >= PREVIEW_DROPS_BEFORE_WARNING && !p->warned) {
            char text[192];
            snprintf(text, sizeof text,
                     "preview %ux%u: %u dropped in a row, the link did not take one before the next was due; "
                     "ask for a smaller or slower preview",
                     (unsigned)p->width, (unsigned)p->height, (unsigned)p->dropped_in_row);
            dc_app_send_log(app, DC_LOG_WARN, text);
            p->warned = 1;
        }
    } else {
        p->dropped_in_row = 0;
    }
    downscale(img, p->scale, p->width, p->height, p->sums, p->pixels);
    p->frame_id = frame_id;
    p->queued = 0;
    p->sending = 1;
    p->made++;
}

int dc_app_preview_send(dc_app *app, int link_full)
{
    dc_app_preview *p = &app->preview;
    const uint32_t total = (uint32_t)p->width * p->height;
    uint32_t budget = 0;
    while (p->sending && !link_full) {
        uint8_t *dst = dc_outbox_chunk_space(&app->out);
        if (dst == NULL || budget >= PREVIEW_PASS_BUDGET)
            return 1;
        uint32_t n = total - p->queued;
        if (n > p->max_chunk)
            n = p->max_chunk;
        dc_msg m;
        memset(&m, 0, sizeof m);
        m.type = DC_MSG_PREVIEW_CHUNK;
        dc_msg_preview_chunk *c = &m.u.preview_chunk;
        c->frame_id = p->frame_id;
        c->width = p->width;
        c->height = p->height;
        c->scale = p->scale;
        c->offset = p->queued;
        c->length = (uint16_t)n;
        c->data = p->pixels + p->queued;
        size_t len = 0, written = 0;
        if (dc_wire_encode(&m, app->payload, app->payload_cap, &len) != DC_WIRE_OK ||
            dc_frame_encode(DC_MSG_PREVIEW_CHUNK, app->tx_seq, app->payload, len, dst, app->out.chunk_cap,
                            &written) != DC_FRAME_OK) {
            app->n.encode_errors++;
            p->sending = 0;
            return 0;
        }
        app->tx_seq++;
        dc_outbox_chunk_commit(&app->out, written);
        p->queued += n;
        budget += n;
        if (p->queued == total)
            p->sending = 0;
        link_full = dc_outbox_pump(&app->out, &app->cfg.link);
    }
    return link_full || p->sending;
}
