/* PROVISION_KEY payload: u8 key_length, key, u8 tag_length, tag
 * (common/PROTOCOL.md, "Station key"). */
#include <string.h>

#include "common/wire_codec.h"

static dc_wire_status check(const dc_msg_provision_key *m)
{
    if (m->key_len < DC_WIRE_KEY_MIN || m->key_len > DC_WIRE_KEY_MAX || m->auth_tag_len > DC_WIRE_AUTH_TAG_MAX)
        return DC_WIRE_E_RANGE;
    return DC_WIRE_OK;
}

dc_wire_status dc_wire_provision_key_encode(const dc_msg_provision_key *m, dc_writer *w)
{
    dc_wire_status s = check(m);
    if (s != DC_WIRE_OK)
        return s;
    dc_writer_u8(w, m->key_len);
    dc_writer_bytes(w, m->key, m->key_len);
    dc_writer_u8(w, m->auth_tag_len);
    dc_writer_bytes(w, m->auth_tag, m->auth_tag_len);
    return DC_WIRE_OK;
}

dc_wire_status dc_wire_provision_key_decode(dc_msg_provision_key *m, dc_reader *r)
{
    /* Lengths are checked against the fixed arrays before any copy. */
    m->key_len = dc_reader_u8(r);
    if (r->overrun)
        return DC_WIRE_E_SHORT;
    if (m->key_len < DC_WIRE_KEY_MIN || m->key_len > DC_WIRE_KEY_MAX)
        return DC_WIRE_E_RANGE;
    const uint8_t *key = dc_reader_take(r, m->key_len);
    m->auth_tag_len = dc_reader_u8(r);
    if (r->overrun || key == NULL)
        return DC_WIRE_E_SHORT;
    if (m->auth_tag_len > DC_WIRE_AUTH_TAG_MAX)
        return DC_WIRE_E_RANGE;
    const uint8_t *tag = dc_reader_take(r, m->auth_tag_len);
    if (r->overrun || (tag == NULL && m->auth_tag_len > 0))
        return DC_WIRE_E_SHORT;
    memcpy(m->key, key, m->key_len);
    if (m->auth_tag_len > 0)
        memcpy(m->auth_tag, tag, m->auth_tag_len);
    return DC_WIRE_OK;
}
