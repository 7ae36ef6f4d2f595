/* Fuzz target: every message decoder (common/wire.h).
 *
 * Input: byte 0 is the message type (any value, unknown ones included),
 * byte 1 options, the rest the payload.
 *   options bit 0: seal an embedded calibration record (WRITE_CALIB, CALIB)
 *                  so its length and CRC are right;
 *   options bit 1: give DOTS a small dot array of (options >> 2) entries
 *                  instead of the full DC_TARGET_MAX_DOTS.
 * Invariants (PROTOCOL.md): an accepted payload is at most the type's
 * maximum and re-encodes to the very same bytes, and one byte less of
 * output space is refused; strings come out terminated and UTF-8; DOTS
 * never writes past the caller's array; a DC_WIRE_E_CALIB names the
 * record's own error; a PREVIEW_CHUNK's pixels are the payload's last
 * bytes and lie inside its frame; a PREVIEW is off or within every limit. */
#include <string.h>

#include "common/image.h"
#include "common/wire.h"
#include "tests/fuzz/fuzz_record.h"
#include "tests/fuzz/fuzz_util.h"

static dc_wire_dot dots[DC_TARGET_MAX_DOTS + 1];
static uint8_t out[DC_FRAME_MAX_PAYLOAD];

static void check_name(const uint8_t len, const char *text, size_t max)
{
    FUZZ_CHECK(len <= max);
    FUZZ_CHECK(strlen(text) == len);
    FUZZ_CHECK(dc_utf8_valid((const uint8_t *)text, len));
}

#define CHECK_NAME(n) check_name((n).len, (n).text, DC_WIRE_NAME_MAX)
#define CHECK_TEXT(n) check_name((n).len, (n).text, DC_WIRE_TEXT_MAX)

static void check_fields(const dc_msg *m, const uint8_t *payload, size_t len)
{
    const dc_msg_preview *p = &m->u.preview;
    const dc_msg_preview_chunk *c = &m->u.preview_chunk;
    switch (m->type) {
    case DC_MSG_HELLO: CHECK_NAME(m->u.hello.host_version); break;
    case DC_MSG_INFO:
        CHECK_NAME(m->u.info.serial);
        CHECK_NAME(m->u.info.firmware_version);
        CHECK_NAME(m->u.info.board);
        CHECK_NAME(m->u.info.sensor);
        break;
    case DC_MSG_SET_TARGET:
        check_name(m->u.set_target.spec_len, m->u.set_target.spec, DC_TARGET_SPEC_MAX);
        FUZZ_CHECK(dc_target_validate(&m->u.set_target.target) == 0);
        break;
    case DC_MSG_DOTS:
        FUZZ_CHECK(m->u.dots.dot_count <= m->u.dots.dots_cap);
        break;
    case DC_MSG_WRITE_CALIB:
    case DC_MSG_CALIB:
        FUZZ_CHECK(dc_calib_validate(m->u.calib.record, m->u.calib.record_len) == DC_CALIB_OK);
        break;
    case DC_MSG_NAK: CHECK_TEXT(m->u.nak.text); break;
    case DC_MSG_PREVIEW:
        if (p->max_width == 0)
            FUZZ_CHECK(p->max_chunk == 0 && p->max_rate_mfps == 0);
        else
            FUZZ_CHECK(p->max_width >= DC_PREVIEW_MIN_WIDTH && p->max_width <= DC_PREVIEW_MAX_WIDTH &&
                       p->max_chunk >= DC_PREVIEW_MIN_CHUNK && p->max_chunk <= DC_PREVIEW_MAX_CHUNK &&
                       p->max_rate_mfps >= 1 && p->max_rate_mfps <= DC_PREVIEW_MAX_RATE_MFPS);
        break;
    case DC_MSG_PREVIEW_CHUNK:
        FUZZ_CHECK(c->length >= 1 && c->length <= DC_PREVIEW_MAX_CHUNK);
        FUZZ_CHECK(c->data == payload + len - c->length && len == DC_PREVIEW_CHUNK_FIXED_SIZE + (size_t)c->length);
        FUZZ_CHECK((uint64_t)c->offset + c->length <= (uint64_t)c->width * c->height);
        FUZZ_CHECK(c->width <= DC_PREVIEW_MAX_WIDTH && c->height <= DC_PREVIEW_MAX_HEIGHT);
        FUZZ_CHECK((uint32_t)c->width * c->scale <= DC_IMAGE_MAX_WIDTH &&
                   (uint32_t)c->height * c->scale <= DC_IMAGE_MAX_HEIGHT);
        break;
    case DC_MSG_LOG: CHECK_TEXT(m->u.log.text); break;
    default: break;
    }
}

static void seal_embedded_record(uint8_t type, uint8_t *payload, size_t len)
{
    size_t at = type == DC_MSG_CALIB ? 1 : 0;
    if (type != DC_MSG_CALIB && type != DC_MSG_WRITE_CALIB)
        return;
    if (len < at + 4)
        return;
    uint32_t rec_len = dc_get_u32le(payload + at);
    if (rec_len <= len - at - 4)
        fuzz_record_seal(payload + at + 4, rec_len);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 2)
        return 0;
    uint8_t type = data[0], options = data[1];
    size_t len = size - 2;
    /* An exactly sized copy: a read past the payload is an ASan report. */
    uint8_t *payload = malloc(len ? len : 1);
    FUZZ_CHECK(payload != NULL);
    if (len > 0)
        memcpy(payload, data + 2, len);
    if (options & 1)
        seal_embedded_record(type, payload, len);

    uint32_t cap = (options & 2) ? (uint32_t)(options >> 2) : DC_TARGET_MAX_DOTS;
    /* A guard entry just past the caller's array must stay untouched. */
    memset(&dots[cap], 0x5A, sizeof dots[cap]);
    dc_msg m;
    memset(&m, 0, sizeof m);
    m.u.dots.dots = dots;
    m.u.dots.dots_cap = cap;
    dc_wire_status s = dc_wire_decode(type, len ? payload : NULL, len, &m);
    dc_wire_dot guard;
    memset(&guard, 0x5A, sizeof guard);
    FUZZ_CHECK(memcmp(&dots[cap], &guard, sizeof guard) == 0);

    if (dc_wire_type_name(type) == NULL)
        FUZZ_CHECK(s == DC_WIRE_E_TYPE);
    if (s == DC_WIRE_E_CALIB)
        FUZZ_CHECK(m.calib_status != DC_CALIB_OK);
    FUZZ_CHECK(dc_wire_status_text(s) != NULL);

    if (s == DC_WIRE_OK) {
        FUZZ_CHECK(m.type == type);
        FUZZ_CHECK(len <= dc_wire_max_payload(type));
        check_fields(&m, payload, len);
        size_t written = 0;
        FUZZ_CHECK(dc_wire_encode(&m, out, sizeof out, &written) == DC_WIRE_OK);
        FUZZ_CHECK(written == len);
        FUZZ_CHECK(len == 0 || memcmp(out, payload, len) == 0);
        if (len > 0) {
            size_t ignored = 0;
            FUZZ_CHECK(dc_wire_encode(&m, out, len - 1, &ignored) == DC_WIRE_E_SPACE);
        }
    }
    free(payload);
    return 0;
}
