/* The station key: an optional HMAC-SHA-256 key that, once provisioned,
 * every WRITE_CALIB must be signed with (common/PROTOCOL.md, "Station key").
 * It lives in its own power-safe store as "DCKY", u8 length, key bytes, and
 * leaves the camera in no message. */
#include <stdio.h>
#include <string.h>

#include "common/bytes.h"
#include "common/hmac.h"
#include "firmware/app/app_internal.h"

#define KEY_MAGIC 0x594B4344u /* "DCKY" in file order */
#define KEY_BLOB_MAX (5 + DC_WIRE_KEY_MAX)

static const char k_write_label[] = "DCAL-WRITE-CALIB-v1";
static const char k_provision_label[] = "DCAL-PROVISION-KEY-v1";

static int key_store_present(const dc_app *app)
{
    return app->cfg.key_store.load != NULL && app->cfg.key_store.save != NULL;
}

/* Parses a stored blob into key/len; 0 when it is not a whole key. */
static int blob_parse(const uint8_t *blob, size_t n, uint8_t *key, uint8_t *len)
{
    if (n < 5 || dc_get_u32le(blob) != KEY_MAGIC)
        return 0;
    uint8_t k = blob[4];
    if (k < DC_WIRE_KEY_MIN || k > DC_WIRE_KEY_MAX || n != (size_t)5 + k)
        return 0;
    memcpy(key, blob + 5, k);
    *len = k;
    return 1;
}

void dc_app_load_station_key(dc_app *app)
{
    app->station_key_len = 0;
    if (!key_store_present(app))
        return;
    uint8_t blob[KEY_BLOB_MAX];
    size_t n = 0;
    uint8_t slot = 0;
    if (app->cfg.key_store.load(app->cfg.key_store.ctx, blob, sizeof blob, &n, &slot) == DC_STORE_OK)
        (void)blob_parse(blob, n, app->station_key, &app->station_key_len);
    memset(blob, 0, sizeof blob);
}

static int tag_valid(const dc_app *app, const char *label, const uint8_t *data, size_t len, const uint8_t *tag,
                     uint8_t tag_len)
{
    if (tag_len != DC_HMAC_TAG)
        return 0;
    dc_hmac h;
    uint8_t want[DC_HMAC_TAG];
    dc_hmac_init(&h, app->station_key, app->station_key_len);
    dc_hmac_update(&h, (const uint8_t *)label, strlen(label));
    dc_hmac_update(&h, data, len);
    dc_hmac_final(&h, want);
    return dc_hmac_equal(want, tag, DC_HMAC_TAG);
}

int dc_app_write_authorised(const dc_app *app, const dc_msg_calib *c)
{
    if (app->station_key_len == 0)
        return 1;
    return tag_valid(app, k_write_label, c->record, c->record_len, c->auth_tag, c->auth_tag_len);
}

void dc_app_answer_provision_key(dc_app *app, const dc_frame *f, const dc_msg_provision_key *k)
{
    if (!key_store_present(app)) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_BAD_STATE, "this camera has no key store");
        return;
    }
    if (app->cfg.gpio.write_protected(app->cfg.gpio.ctx)) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_WRITE_PROTECTED, "write-protect asserted; key unchanged");
        return;
    }
    uint8_t blob[KEY_BLOB_MAX];
    dc_put_u32le(blob, KEY_MAGIC);
    blob[4] = k->key_len;
    memcpy(blob + 5, k->key, k->key_len);
    /* Re-keying is signed by the current key over the new key's length and bytes. */
    if (app->station_key_len != 0 &&
        !tag_valid(app, k_provision_label, blob + 4, (size_t)1 + k->key_len, k->auth_tag, k->auth_tag_len)) {
        memset(blob, 0, sizeof blob);
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_AUTH_FAILED,
                        "a station key is already set; a new one must be signed with it");
        return;
    }
    size_t n = (size_t)5 + k->key_len;
    uint8_t slot = 0;
    dc_store_status s = app->cfg.key_store.save(app->cfg.key_store.ctx, blob, n, &slot);
    uint8_t back[KEY_BLOB_MAX];
    size_t back_len = 0;
    int same = s == DC_STORE_OK &&
               app->cfg.key_store.load(app->cfg.key_store.ctx, back, sizeof back, &back_len, &slot) == DC_STORE_OK &&
               back_len == n && memcmp(back, blob, n) == 0;
    memset(blob, 0, sizeof blob);
    memset(back, 0, sizeof back);
    /* Whatever the store now holds is the key in force, so RAM follows it. */
    dc_app_load_station_key(app);
    if (!same) {
        dc_app_send_nak(app, f->type, f->seq, DC_NAK_STORE_FAILED, "key store write or read-back failed");
        return;
    }
    dc_app_send_ack(app, f->type, f->seq, k->key_len);
}
