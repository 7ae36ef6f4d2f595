/* The camera's answers to host commands (common/PROTOCOL.md, section 2). */
#include <stdio.h>
#include <string.h>

#include "common/bytes.h"
#include "common/calib.h"
#include "firmware/app/app_internal.h"
#include "firmware/app/measure.h"

/* The record's sequence field (offset 12, PROTOCOL.md section 4). */
static uint32_t record_sequence(const uint8_t *rec) { return dc_get_u32le(rec + 12); }

/* The measure tables borrow from the record: decode them again after the
 * record changed, or stop measuring when the new one cannot. */
static void calib_changed(dc_app *app)
{
    if (!(app->flags & DC_STREAM_FLAG_MEASURE))
        return;
    if (dc_calib_decode(app->calib, app->calib_len, &app->measure_calib) != DC_CALIB_OK ||
        !dc_measure_ready(&app->measure_calib))
        app->flags &= (uint8_t)~DC_STREAM_FLAG_MEASURE;
}

/* After a failed save the RAM copy follows whatever the store now holds. */
static void reload_from_store(dc_app *app)
{
    size_t len = 0;
    uint8_t slot = 0;
    if (app->cfg.store.load(app->cfg.store.ctx, app->calib_scratch, DC_CALIB_MAX_SIZE, &len, &slot) == DC_STORE_OK &&
        dc_calib_validate(app->calib_scratch, len) == DC_CALIB_OK) {
        memcpy(app->calib, app->calib_scratch, len);
        app->calib_len = len;
        app->calib_slot = slot;
        calib_changed(app);
    }
}

static void answer_hello(dc_app *app, uint16_t seq)
{
    dc_msg m;
    dc_app_msg_init(&m, DC_MSG_INFO);
    dc_msg_info *i = &m.u.info;
    (void)dc_wire_name_set(&i->serial, app->serial);
    (void)dc_wire_name_set(&i->firmware_version, DC_APP_FIRMWARE_VERSION);
    i->protocol_version = DC_PROTOCOL_VERSION;
    (void)dc_wire_name_set(&i->board, app->board);
    (void)dc_wire_name_set(&i->sensor, app->cam.sensor);
    i->width = (uint16_t)app->cam.width;
    i->height = (uint16_t)app->cam.height;
    const uint8_t *rec = dc_app_calib(app);
    if (rec != NULL) {
        i->calib_present = 1;
        i->calib_sequence = record_sequence(rec);
        i->calib_crc = dc_calib_stored_crc(rec, app->calib_len);
    }
    i->max_rate_mfps = app->cam.max_rate_mfps;
    i->capabilities = DC_INFO_CAP_TRIGGER | DC_INFO_CAP_MEASURE;
    if (app->station_key_len != 0)
        i->capabilities |= DC_INFO_CAP_STATION_KEY;
    dc_app_send_reply(app, &m, seq);
}

static void answer_set_target(dc_app *app, const dc_frame *f, const dc_msg *m, dc_wire_status ws)
{
    if (ws == DC_WIRE_E_TARGET) {
        /* Run the parser again on the raw spec for its message. */
        char err[DC_TARGET_ERR_MAX];
        dc_target t;
        size_t n = f->payload_len > 0 ? f->payload[0] : 0;
        if (n + 1 > f->payload_len)
            n = f->payload_len > 0 ? f->payload_len - 1 : 0;
        err[0] = '\0';
        (void)dc_target_parse((const char *)f->payload + 1, n, &t, err, sizeof err);
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_BAD_TARGET, err);
        return;
    }
    const dc_target *t = &m->u.set_target.target;
    size_t need = dc_detect_arena_bytes(app->cam.width, app->cam.height, t);
    if (need > app->arena.capacity) {
        char text[96];
        snprintf(text, sizeof text, "board needs %zu bytes of detector scratch, the camera has %zu", need,
                 app->arena.capacity);
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_BAD_TARGET, text);
        return;
    }
    /* the board's coded table is built here, once, not per frame */
    app->has_target = dc_detector_init(&app->detector, t) == 0;
    if (!app->has_target) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_BAD_TARGET, "invalid target");
        return;
    }
    dc_app_send_ack(app, f->type, f->seq, dc_target_dot_count(t));
}

static void answer_start_stream(dc_app *app, const dc_frame *f, const dc_msg_start_stream *s)
{
    if (!app->has_target) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_NO_TARGET, "SET_TARGET first");
        return;
    }
    if (s->flags & DC_STREAM_FLAG_MEASURE) {
        const uint8_t *rec = dc_app_calib(app);
        if (rec == NULL) {
            dc_app_send_nak(app, f->type, f->seq, DC_NAK_NO_CALIB, "measure mode needs a stored calibration");
            return;
        }
        if (dc_calib_decode(rec, app->calib_len, &app->measure_calib) != DC_CALIB_OK ||
            !dc_measure_ready(&app->measure_calib)) {
            dc_app_send_nak(app, f->type, f->seq, DC_NAK_NO_CALIB,
                            "the stored calibration has no work-plane pose and undistortion table");
            return;
        }
    }
    uint32_t rate = app->cam.max_rate_mfps;
    if (s->max_rate_mfps != 0 && s->max_rate_mfps < rate)
        rate = s->max_rate_mfps;
    app->mode = s->mode;
    app->flags = s->flags;
    app->period_us = 1000000000ull / rate;
    app->next_due_us = dc_app_now_us(app);
    app->trigger_seen = app->cfg.gpio.trigger_edges(app->cfg.gpio.ctx);
    app->captures_pending = 0;
    app->rate_count = 0;
    app->n.failing = 0; /* a camera still failing is reported to this stream again */
    app->state = DC_APP_STREAMING;
    dc_app_send_ack(app, f->type, f->seq, rate);
}

static void answer_capture(dc_app *app, const dc_frame *f)
{
    if (!app->has_target) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_NO_TARGET, "SET_TARGET first");
        return;
    }
    if (app->state == DC_APP_STREAMING && app->mode != DC_STREAM_SINGLE) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_BAD_STATE, "CAPTURE needs single-capture mode");
        return;
    }
    if (app->state != DC_APP_STREAMING) {
        /* A one-off capture from idle: single mode without flags. */
        app->state = DC_APP_STREAMING;
        app->mode = DC_STREAM_SINGLE;
        app->flags = 0;
    }
    app->captures_pending++;
    dc_app_send_ack(app, f->type, f->seq, app->captures_pending);
}

static void answer_write_calib(dc_app *app, const dc_frame *f, const dc_msg *m, dc_wire_status ws)
{
    char text[DC_WIRE_TEXT_MAX + 1];
    if (ws == DC_WIRE_E_CALIB) {
        snprintf(text, sizeof text, "record refused: %s", dc_calib_status_text(m->calib_status));
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_CALIB_INVALID, text);
        return;
    }
    const dc_msg_calib *c = &m->u.calib;
    if (app->cfg.gpio.write_protected(app->cfg.gpio.ctx)) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_WRITE_PROTECTED, "write-protect asserted; store unchanged");
        return;
    }
    if (!dc_app_write_authorised(app, c)) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_AUTH_FAILED,
                        c->auth_tag_len == 0 ? "a station key is set: WRITE_CALIB needs its tag; store unchanged"
                                             : "tag does not match the station key; store unchanged");
        return;
    }
    if (c->calib.width != app->cam.width || c->calib.height != app->cam.height) {
        snprintf(text, sizeof text, "record is for %ux%u, this camera is %dx%d", c->calib.width, c->calib.height,
                 (int)app->cam.width, (int)app->cam.height);
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_CALIB_MISMATCH, text);
        return;
    }
    if (strcmp(c->calib.serial, app->serial) != 0) {
        snprintf(text, sizeof text, "record is for serial '%s', this camera is '%s'", c->calib.serial, app->serial);
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_CALIB_MISMATCH, text);
        return;
    }
    const uint8_t *old = dc_app_calib(app);
    uint32_t crc = dc_calib_stored_crc(c->record, c->record_len);
    if (old != NULL && app->calib_len == c->record_len && memcmp(old, c->record, c->record_len) == 0) {
        dc_app_send_ack(app, f->type, f->seq, crc); /* a repeated write: already stored */
        return;
    }
    if (old != NULL && c->calib.sequence <= record_sequence(old)) {
        snprintf(text, sizeof text, "sequence %u is not above the stored %u", c->calib.sequence,
                 record_sequence(old));
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_BAD_STATE, text);
        return;
    }
    uint8_t slot = 0;
    dc_store_status s = app->cfg.store.save(app->cfg.store.ctx, c->record, c->record_len, &slot);
    if (s != DC_STORE_OK) {
        snprintf(text, sizeof text, "store: %s", app->cfg.store.last_error(app->cfg.store.ctx));
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_STORE_FAILED, text);
        reload_from_store(app);
        return;
    }
    /* Read back what the store now returns: it must be this record. */
    size_t len = 0;
    uint8_t got_slot = 0;
    if (app->cfg.store.load(app->cfg.store.ctx, app->calib_scratch, DC_CALIB_MAX_SIZE, &len, &got_slot) !=
            DC_STORE_OK ||
        len != c->record_len || memcmp(app->calib_scratch, c->record, len) != 0) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_STORE_FAILED, "read-back differs from the record written");
        reload_from_store(app);
        return;
    }
    memcpy(app->calib, app->calib_scratch, len);
    app->calib_len = len;
    app->calib_slot = got_slot;
    calib_changed(app);
    dc_app_send_ack(app, f->type, f->seq, crc);
}

static void answer_read_calib(dc_app *app, const dc_frame *f)
{
    const uint8_t *rec = dc_app_calib(app);
    if (rec == NULL) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_NO_CALIB, "no calibration stored");
        return;
    }
    dc_msg m;
    dc_app_msg_init(&m, DC_MSG_CALIB);
    m.u.calib.record = rec;
    m.u.calib.record_len = (uint32_t)app->calib_len;
    m.u.calib.slot = app->calib_slot;
    dc_app_send_reply(app, &m, f->seq);
}

static void answer_stats(dc_app *app, const dc_frame *f)
{
    dc_msg m;
    dc_app_msg_init(&m, DC_MSG_STATS);
    dc_app_fill_stats(app, &m.u.stats);
    dc_app_send_reply(app, &m, f->seq);
}

void dc_app_handle_frame(dc_app *app, const dc_frame *f)
{
    dc_msg m;
    memset(&m, 0, sizeof m);
    dc_wire_status ws = DC_WIRE_E_TYPE;
    if (dc_wire_type_name(f->type) != NULL)
        ws = dc_wire_decode(f->type, f->payload, f->payload_len, &m);
    if (ws == DC_WIRE_E_TYPE) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_UNKNOWN_TYPE, "unknown message type");
        return;
    }
    int tolerated = (f->type == DC_MSG_SET_TARGET && ws == DC_WIRE_E_TARGET) ||
                    (f->type == DC_MSG_WRITE_CALIB && ws == DC_WIRE_E_CALIB) ||
                    (f->type == DC_MSG_PREVIEW && ws == DC_WIRE_E_RANGE);
    if (ws != DC_WIRE_OK && !tolerated) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_BAD_FRAME, dc_wire_status_text(ws));
        return;
    }
    switch (f->type) {
    case DC_MSG_HELLO: answer_hello(app, f->seq); break;
    case DC_MSG_SET_TARGET: answer_set_target(app, f, &m, ws); break;
    case DC_MSG_START_STREAM: answer_start_stream(app, f, &m.u.start_stream); break;
    case DC_MSG_STOP_STREAM:
        app->state = DC_APP_IDLE;
        app->captures_pending = 0;
        dc_app_send_ack(app, f->type, f->seq, app->n.frames);
        break;
    case DC_MSG_CAPTURE: answer_capture(app, f); break;
    case DC_MSG_WRITE_CALIB: answer_write_calib(app, f, &m, ws); break;
    case DC_MSG_READ_CALIB: answer_read_calib(app, f); break;
    case DC_MSG_GET_STATS: answer_stats(app, f); break;
    case DC_MSG_PROVISION_KEY: dc_app_answer_provision_key(app, f, &m.u.provision_key); break;
    case DC_MSG_PREVIEW: dc_app_answer_preview(app, f, &m, ws); break;
    default:
        /* Messages a camera sends, never receives. */
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_UNKNOWN_TYPE, "not a command the camera handles");
        break;
    }
}
