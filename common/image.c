#include "common/image.h"

int dc_image_valid(const dc_image *img)
{
    return img != NULL && img->data != NULL && img->width > 0 && img->height > 0 &&
           img->width <= DC_IMAGE_MAX_WIDTH && img->height <= DC_IMAGE_MAX_HEIGHT && img->stride >= img->width;
}

int dc_image_init(dc_image *img, int32_t width, int32_t height, int32_t stride, const uint8_t *data)
{
    if (img == NULL)
        return -1;
    dc_image view = {width, height, stride, data};
    if (!dc_image_valid(&view))
        return -1;
    *img = view;
    return 0;
}
