/* DOTS: one frame's detection, the message the camera sends most. */
#include <string.h>

#include "common/image.h"
#include "common/wire_codec.h"

#define ANGLE_LIMIT ((int64_t)180 * DC_Q16_ONE)

static dc_wire_status header_check(const dc_msg_dots *m)
{
    if (m->status > DC_WIRE_STATUS_MAX || m->reason > DC_WIRE_REASON_MAX)
        return DC_WIRE_E_RANGE;
    /* NOT_FOUND (2) always says why and carries no dots; the others carry no reason. */
    if (m->status == 2 ? (m->reason == 0 || m->dot_count != 0) : m->reason != 0)
        return DC_WIRE_E_RANGE;
    if (m->flags & ~DC_DOTS_FLAG_MEASURED)
        return DC_WIRE_E_RESERVED;
    if (m->width < 1 || m->height < 1 || m->width > DC_IMAGE_MAX_WIDTH || m->height > DC_IMAGE_MAX_HEIGHT)
        return DC_WIRE_E_RANGE;
    if (m->dot_count > DC_TARGET_MAX_DOTS)
        return DC_WIRE_E_COUNT;
    return DC_WIRE_OK;
}

/* A dot lies in the image (pixel centres 0..w-1, so edges at -0.5 and
 * w-0.5), has a proper ellipse, and follows the previous one row-major. */
static dc_wire_status dot_check(const dc_msg_dots *m, const dc_wire_dot *d, const dc_wire_dot *prev)
{
    const int64_t half = DC_Q16_HALF;
    if (d->row < 0 || d->col < 0 || d->row >= DC_TARGET_MAX_SIDE || d->col >= DC_TARGET_MAX_SIDE)
        return DC_WIRE_E_RANGE;
    if (prev != NULL && (d->row < prev->row || (d->row == prev->row && d->col <= prev->col)))
        return DC_WIRE_E_RANGE;
    if (d->u < -half || d->v < -half || d->u > (int64_t)m->width * DC_Q16_ONE - half ||
        d->v > (int64_t)m->height * DC_Q16_ONE - half)
        return DC_WIRE_E_RANGE;
    if (d->minor < 0 || d->major < d->minor || d->angle_deg < 0 || d->angle_deg >= ANGLE_LIMIT ||
        d->residual < 0)
        return DC_WIRE_E_RANGE;
    if ((m->flags & DC_DOTS_FLAG_MEASURED) && d->radius_mm < 0)
        return DC_WIRE_E_RANGE;
    return DC_WIRE_OK;
}

dc_wire_status dc_wire_dots_encode(const dc_msg_dots *m, dc_writer *w)
{
    dc_wire_status s = header_check(m);
    if (s != DC_WIRE_OK)
        return s;
    if (m->dot_count > 0 && m->dots == NULL)
        return DC_WIRE_E_ARG;
    dc_writer_u32(w, m->frame_id);
    dc_writer_u64(w, m->timestamp_us);
    dc_writer_u8(w, m->status);
    dc_writer_u8(w, m->reason);
    dc_writer_u8(w, m->flags);
    dc_writer_u8(w, 0);
    dc_writer_u32(w, m->detect_time_us);
    dc_writer_u16(w, m->width);
    dc_writer_u16(w, m->height);
    dc_writer_u16(w, m->dot_count);
    dc_writer_u16(w, m->candidate_count);
    for (uint32_t i = 0; i < m->dot_count; i++) {
        const dc_wire_dot *d = &m->dots[i];
        s = dot_check(m, d, i > 0 ? &m->dots[i - 1] : NULL);
        if (s != DC_WIRE_OK)
            return s;
        dc_writer_u16(w, (uint16_t)d->row);
        dc_writer_u16(w, (uint16_t)d->col);
        const dc_q16 q[] = {d->u, d->v, d->major, d->minor, d->angle_deg, d->residual};
        for (size_t k = 0; k < sizeof q / sizeof q[0]; k++)
            dc_writer_u32(w, (uint32_t)q[k]);
        dc_writer_u16(w, d->contrast);
        dc_writer_u16(w, d->edge_points);
        if (m->flags & DC_DOTS_FLAG_MEASURED) {
            dc_writer_u32(w, (uint32_t)d->x_mm);
            dc_writer_u32(w, (uint32_t)d->y_mm);
            dc_writer_u32(w, (uint32_t)d->radius_mm);
        }
    }
    return DC_WIRE_OK;
}

dc_wire_status dc_wire_dots_decode(dc_msg_dots *m, dc_reader *r)
{
    m->frame_id = dc_reader_u32(r);
    m->timestamp_us = dc_reader_u64(r);
    m->status = dc_reader_u8(r);
    m->reason = dc_reader_u8(r);
    m->flags = dc_reader_u8(r);
    uint8_t reserved = dc_reader_u8(r);
    m->detect_time_us = dc_reader_u32(r);
    m->width = dc_reader_u16(r);
    m->height = dc_reader_u16(r);
    m->dot_count = dc_reader_u16(r);
    m->candidate_count = dc_reader_u16(r);
    if (r->overrun)
        return DC_WIRE_E_SHORT;
    if (reserved != 0)
        return DC_WIRE_E_RESERVED;
    dc_wire_status s = header_check(m);
    if (s != DC_WIRE_OK)
        return s;
    if (m->dot_count > m->dots_cap || (m->dot_count > 0 && m->dots == NULL))
        return DC_WIRE_E_COUNT;
    size_t per_dot = (m->flags & DC_DOTS_FLAG_MEASURED) ? DC_DOT_MEASURED_SIZE : DC_DOT_SIZE;
    /* The size is known from the header: check it before reading any dot. */
    size_t need = (size_t)m->dot_count * per_dot;
    if (dc_reader_left(r) != need)
        return dc_reader_left(r) < need ? DC_WIRE_E_SHORT : DC_WIRE_E_TRAILING;
    for (uint32_t i = 0; i < m->dot_count; i++) {
        dc_wire_dot *d = &m->dots[i];
        memset(d, 0, sizeof *d);
        d->row = (int16_t)dc_reader_u16(r);
        d->col = (int16_t)dc_reader_u16(r);
        d->u = (dc_q16)dc_reader_u32(r);
        d->v = (dc_q16)dc_reader_u32(r);
        d->major = (dc_q16)dc_reader_u32(r);
        d->minor = (dc_q16)dc_reader_u32(r);
        d->angle_deg = (dc_q16)dc_reader_u32(r);
        d->residual = (dc_q16)dc_reader_u32(r);
        d->contrast = dc_reader_u16(r);
        d->edge_points = dc_reader_u16(r);
        if (m->flags & DC_DOTS_FLAG_MEASURED) {
            d->x_mm = (dc_q16)dc_reader_u32(r);
            d->y_mm = (dc_q16)dc_reader_u32(r);
            d->radius_mm = (dc_q16)dc_reader_u32(r);
        }
        s = dot_check(m, d, i > 0 ? &m->dots[i - 1] : NULL);
        if (s != DC_WIRE_OK)
            return s;
    }
    return r->overrun ? DC_WIRE_E_SHORT : DC_WIRE_OK;
}
