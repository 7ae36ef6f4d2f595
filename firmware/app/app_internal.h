/* Shared between the app's files; not part of its interface. */
#ifndef DC_APP_INTERNAL_H
#define DC_APP_INTERNAL_H

#include <string.h>

#include "firmware/app/app.h"

/* m all zero but for its type: how every message the app sends starts. */
static inline void dc_app_msg_init(dc_msg *m, uint8_t type)
{
    memset(m, 0, sizeof *m);
    m->type = type;
}

/* Encodes m and queues it as an answer frame with sequence seq. */
void dc_app_send_reply(dc_app *app, const dc_msg *m, uint16_t seq);
void dc_app_send_ack(dc_app *app, uint8_t type, uint16_t seq, uint32_t value);
void dc_app_send_nak(dc_app *app, uint8_t type, uint16_t seq, uint16_t code, const char *text);
void dc_app_send_log(dc_app *app, uint8_t level, const char *text);

uint64_t dc_app_now_us(const dc_app *app);

/* Station key (station_key.c). Loads the key from cfg.key_store at start-up. */
void dc_app_load_station_key(dc_app *app);
/* 1 when no key is set, or when the tag is HMAC(key, "DCAL-WRITE-CALIB-v1" || record). */
int dc_app_write_authorised(const dc_app *app, const dc_msg_calib *c);
void dc_app_answer_provision_key(dc_app *app, const dc_frame *f, const dc_msg_provision_key *k);

/* Previews (preview.c). Bytes of the memory block they need for this
 * sensor, and the carving of it. */
size_t dc_app_preview_bytes(int32_t width, int32_t height);
int dc_app_preview_init(dc_app *app, dc_arena *carve);
void dc_app_answer_preview(dc_app *app, const dc_frame *f, const dc_msg *m, dc_wire_status ws);
/* After the frame's DOTS is queued: downscales it when a preview is due. */
void dc_app_preview_frame(dc_app *app, const dc_image *img, uint32_t frame_id, uint64_t t_us);
/* Queues chunks while the link takes everything else; link_full is the
 * last pump's answer. Returns 1 while chunks remain to be written. */
int dc_app_preview_send(dc_app *app, int link_full);

/* The store's record, or NULL when none. */
static inline const uint8_t *dc_app_calib(const dc_app *app) { return app->calib_len ? app->calib : NULL; }

#endif
