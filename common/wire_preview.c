/* PREVIEW and PREVIEW_CHUNK (common/PROTOCOL.md 3.7): the host's request for
 * downscaled frames, and the pieces of one such frame. */
#include "common/image.h"
#include "common/wire_codec.h"

static dc_wire_status preview_check(const dc_msg_preview *m)
{
    if (m->max_width == 0) /* off: nothing else may be set, so "off" has one form */
        return m->max_chunk == 0 && m->max_rate_mfps == 0 ? DC_WIRE_OK : DC_WIRE_E_RANGE;
    if (m->max_width < DC_PREVIEW_MIN_WIDTH || m->max_width > DC_PREVIEW_MAX_WIDTH)
        return DC_WIRE_E_RANGE;
    if (m->max_chunk < DC_PREVIEW_MIN_CHUNK || m->max_chunk > DC_PREVIEW_MAX_CHUNK)
        return DC_WIRE_E_RANGE;
    if (m->max_rate_mfps < 1 || m->max_rate_mfps > DC_PREVIEW_MAX_RATE_MFPS)
        return DC_WIRE_E_RANGE;
    return DC_WIRE_OK;
}

dc_wire_status dc_wire_preview_encode(const dc_msg_preview *m, dc_writer *w)
{
    dc_wire_status s = preview_check(m);
    if (s != DC_WIRE_OK)
        return s;
    dc_writer_u16(w, m->max_width);
    dc_writer_u16(w, m->max_chunk);
    dc_writer_u32(w, m->max_rate_mfps);
    return DC_WIRE_OK;
}

dc_wire_status dc_wire_preview_decode(dc_msg_preview *m, dc_reader *r)
{
    m->max_width = dc_reader_u16(r);
    m->max_chunk = dc_reader_u16(r);
    m->max_rate_mfps = dc_reader_u32(r);
    if (r->overrun)
        return DC_WIRE_E_SHORT;
    return preview_check(m);
}

/* Everything but the data pointer; total is the wire's total_size. */
static dc_wire_status chunk_check(const dc_msg_preview_chunk *m, uint32_t total)
{
    if (m->width < 1 || m->height < 1 || m->width > DC_PREVIEW_MAX_WIDTH || m->height > DC_PREVIEW_MAX_HEIGHT)
        return DC_WIRE_E_RANGE;
    /* The frame it shows is a camera image: scale x size within the image limits. */
    if (m->scale < 1 || (uint32_t)m->width * m->scale > DC_IMAGE_MAX_WIDTH ||
        (uint32_t)m->height * m->scale > DC_IMAGE_MAX_HEIGHT)
        return DC_WIRE_E_RANGE;
    if (total != (uint32_t)m->width * m->height)
        return DC_WIRE_E_RANGE;
    if (m->length < 1 || m->length > DC_PREVIEW_MAX_CHUNK || m->offset > total || total - m->offset < m->length)
        return DC_WIRE_E_RANGE;
    return DC_WIRE_OK;
}

dc_wire_status dc_wire_preview_chunk_encode(const dc_msg_preview_chunk *m, dc_writer *w)
{
    uint32_t total = (uint32_t)m->width * m->height;
    dc_wire_status s = chunk_check(m, total);
    if (s != DC_WIRE_OK)
        return s;
    if (m->data == NULL)
        return DC_WIRE_E_ARG;
    dc_writer_u32(w, m->frame_id);
    dc_writer_u16(w, m->width);
    dc_writer_u16(w, m->height);
    dc_writer_u16(w, m->scale);
    dc_writer_u32(w, total);
    dc_writer_u32(w, m->offset);
    dc_writer_u16(w, m->length);
    dc_writer_bytes(w, m->data, m->length);
    return DC_WIRE_OK;
}

dc_wire_status dc_wire_preview_chunk_decode(dc_msg_preview_chunk *m, dc_reader *r)
{
    m->frame_id = dc_reader_u32(r);
    m->width = dc_reader_u16(r);
    m->height = dc_reader_u16(r);
    m->scale = dc_reader_u16(r);
    uint32_t total = dc_reader_u32(r);
    m->offset = dc_reader_u32(r);
    m->length = dc_reader_u16(r);
    m->data = NULL;
    if (r->overrun)
        return DC_WIRE_E_SHORT;
    dc_wire_status s = chunk_check(m, total);
    if (s != DC_WIRE_OK)
        return s;
    m->data = dc_reader_take(r, m->length);
    return m->data == NULL ? DC_WIRE_E_SHORT : DC_WIRE_OK;
}
