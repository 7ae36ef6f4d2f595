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

/* The store's record, or NULL when none. */
static inline const uint8_t *dc_app_calib(const dc_app *app) { return app->calib_len ? app->calib : NULL; }

#endif
