/* Shared between the app's files; not part of its interface. */
#ifndef DC_APP_INTERNAL_H
#define DC_APP_INTERNAL_H

#include "firmware/app/app.h"

/* Encodes m and queues it as an answer frame with sequence seq. */
void dc_app_send_reply(dc_app *app, const dc_msg *m, uint16_t seq);
void dc_app_send_ack(dc_app *app, uint8_t type, uint16_t seq, uint32_t value);
void dc_app_send_nak(dc_app *app, uint8_t type, uint16_t seq, uint16_t code, const char *text);
void dc_app_send_log(dc_app *app, uint8_t level, const char *text);

uint64_t dc_app_now_us(const dc_app *app);

/* The store's record, or NULL when none. */
static inline const uint8_t *dc_app_calib(const dc_app *app) { return app->calib_len ? app->calib : NULL; }

#endif
