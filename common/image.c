#include "common/image.h"

int dc_image_init(dc_image *img, int32_t width, int32_t height, int32_t stride, const uint8_t *data)
{
    if (img == NULL || data == NULL)
        return -1;
    if (width <= 0 || height <= 0 || width > DC_IMAGE_MAX_WIDTH || height > DC_IMAGE_MAX_HEIGHT)
        return -1;
    if (stride < width)
        return -1;
    img->width = width;
    img->height = height;
    img->stride = stride;
    img->data = data;
    return 0;
}
