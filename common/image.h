/* An 8-bit grey image view: a borrowed pixel buffer, never owned. */
#ifndef DC_COMMON_IMAGE_H
#define DC_COMMON_IMAGE_H

#include <stddef.h>
#include <stdint.h>

typedef struct {
    int32_t width;
    int32_t height;
    int32_t stride; /* bytes from one row to the next, >= width */
    const uint8_t *data;
} dc_image;

/* Largest frame any dotcal pipeline accepts (DESIGN: up to 4096x3072). */
#define DC_IMAGE_MAX_WIDTH 8192
#define DC_IMAGE_MAX_HEIGHT 8192

/* Fills *img after checking the sizes; returns 0, or -1 when data is NULL,
 * a size is not positive or over the maximum, or stride < width. */
int dc_image_init(dc_image *img, int32_t width, int32_t height, int32_t stride, const uint8_t *data);

/* 1 when img is a view dc_image_init would accept (a caller may fill the
 * struct by hand), else 0; NULL is not valid. */
int dc_image_valid(const dc_image *img);

static inline const uint8_t *dc_image_row(const dc_image *img, int32_t y)
{
    return img->data + (size_t)y * (size_t)img->stride;
}

static inline uint8_t dc_image_at(const dc_image *img, int32_t x, int32_t y)
{
    return dc_image_row(img, y)[x];
}

#endif
