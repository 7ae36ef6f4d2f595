/* The grey frame inside a camera buffer: where the Y (luma) samples of the
 * pixel formats a libcamera camera may offer lie, checked against the bytes
 * that are really there. Pure C without libcamera, so it is unit-tested on
 * frames whose Y is known (tests/c/linux/test_grey_frame.c).
 *
 * Planar layouts (R8, and the Y plane of NV12/NV21/YUV420/YVU420) are
 * already grey: the image is a view of the plane, no copy. Packed 4:2:2
 * (YUYV and its byte orders) interleaves chroma with Y: the Y bytes are
 * copied into a buffer the caller allocated once for the mode. */
#ifndef DC_LINUX_GREY_FRAME_H
#define DC_LINUX_GREY_FRAME_H

#include <stddef.h>
#include <stdint.h>

#include "common/image.h"

typedef enum {
    DC_GREY_PLANAR = 0, /* one byte of Y per pixel at row * stride + x */
    DC_GREY_Y_EVEN = 1, /* YUYV, YVYU: Y at byte 2x of a row */
    DC_GREY_Y_ODD = 2,  /* UYVY, VYUY: Y at byte 2x + 1 of a row */
} dc_grey_layout;

typedef struct {
    dc_grey_layout layout;
    int32_t width, height; /* px */
    int32_t stride;        /* bytes from one row of the first plane to the next */
} dc_grey_format;

/* The first plane of one buffer: libcamera's FrameBuffer::Plane (offset,
 * length) inside a mapping of map_len bytes. */
typedef struct {
    const uint8_t *map;
    size_t map_len;
    size_t offset, length;
} dc_grey_plane;

/* Bytes one row of pixels occupies (width for planar, 2 x width packed). */
size_t dc_grey_row_bytes(const dc_grey_format *f);

/* 0 when the format is usable and the plane holds every byte the frame's
 * Y is read from (never past the plane or the mapping); else -1 and *why. */
int dc_grey_check(const dc_grey_format *f, const dc_grey_plane *p, const char **why);

/* Bytes of the caller's buffer a packed layout needs (width x height), 0 for
 * planar layouts, which need none. */
size_t dc_grey_scratch_bytes(const dc_grey_format *f);

/* Fills *out with the frame's grey image: a view of the plane (planar) or of
 * scratch, into which the Y bytes are copied packed (stride = width).
 * Returns 0, or -1 with *why when dc_grey_check fails or scratch is short. */
int dc_grey_extract(const dc_grey_format *f, const dc_grey_plane *p, uint8_t *scratch, size_t scratch_cap,
                    dc_image *out, const char **why);

#endif
