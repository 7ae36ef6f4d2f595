/* Y samples out of a camera buffer; see grey_frame.h. */
#include "firmware/hal/linux/grey_frame.h"

size_t dc_grey_row_bytes(const dc_grey_format *f)
{
    return f->layout == DC_GREY_PLANAR ? (size_t)f->width : 2u * (size_t)f->width;
}

int dc_grey_check(const dc_grey_format *f, const dc_grey_plane *p, const char **why)
{
    if (f->layout != DC_GREY_PLANAR && f->layout != DC_GREY_Y_EVEN && f->layout != DC_GREY_Y_ODD) {
        *why = "unknown pixel layout";
        return -1;
    }
    if (f->width <= 0 || f->height <= 0 || f->width > DC_IMAGE_MAX_WIDTH || f->height > DC_IMAGE_MAX_HEIGHT) {
        *why = "frame size outside 1..8192";
        return -1;
    }
    size_t row = dc_grey_row_bytes(f);
    if (f->stride <= 0 || (size_t)f->stride < row) {
        *why = "stride shorter than a row of pixels";
        return -1;
    }
    if (p->map == NULL || p->offset > p->map_len || p->length > p->map_len - p->offset) {
        *why = "plane lies outside its mapping";
        return -1;
    }
    /* The last row need not be padded to the stride (a driver may end the
     * buffer there). A 32-bit board's size_t could overflow stride x rows:
     * test that first. */
    size_t rows_before = (size_t)(f->height - 1);
    if (rows_before != 0 && (size_t)f->stride > (SIZE_MAX - row) / rows_before) {
        *why = "plane too short for stride x height";
        return -1;
    }
    if (rows_before * (size_t)f->stride + row > p->length) {
        *why = "plane too short for stride x height";
        return -1;
    }
    return 0;
}

size_t dc_grey_scratch_bytes(const dc_grey_format *f)
{
    if (f->layout == DC_GREY_PLANAR || f->width <= 0 || f->height <= 0)
        return 0;
    return (size_t)f->width * (size_t)f->height;
}

int dc_grey_extract(const dc_grey_format *f, const dc_grey_plane *p, uint8_t *scratch, size_t scratch_cap,
                    dc_image *out, const char **why)
{
    if (dc_grey_check(f, p, why) != 0)
        return -1;
    const uint8_t *plane = p->map + p->offset;
    if (f->layout == DC_GREY_PLANAR) {
        if (dc_image_init(out, f->width, f->height, f->stride, plane) != 0) {
            *why = "frame not a valid image";
            return -1;
        }
        return 0;
    }
    size_t need = dc_grey_scratch_bytes(f);
    if (scratch == NULL || scratch_cap < need) {
        *why = "grey buffer smaller than width x height";
        return -1;
    }
    size_t first = f->layout == DC_GREY_Y_ODD ? 1u : 0u;
    for (int32_t y = 0; y < f->height; y++) {
        const uint8_t *src = plane + (size_t)y * (size_t)f->stride + first;
        uint8_t *dst = scratch + (size_t)y * (size_t)f->width;
        for (int32_t x = 0; x < f->width; x++)
            dst[x] = src[2 * (size_t)x];
    }
    if (dc_image_init(out, f->width, f->height, f->width, scratch) != 0) {
        *why = "frame not a valid image";
        return -1;
    }
    return 0;
}
