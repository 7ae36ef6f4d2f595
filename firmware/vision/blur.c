#include "firmware/vision/blur.h"

void dc_blur_column5_u8(const uint8_t *const rows[5], int32_t n, int16_t *out)
{
    const uint8_t *r0 = rows[0], *r1 = rows[1], *r2 = rows[2], *r3 = rows[3], *r4 = rows[4];
    for (int32_t x = 0; x < n; x++)
        out[x] = (int16_t)(r0[x] + r4[x] + 4 * (r1[x] + r3[x]) + 6 * r2[x]);
}

void dc_blur_row5_i16(const int16_t *in, int32_t n, int16_t *out)
{
    if (n < 5) {
        for (int32_t x = 0; x < n; x++)
            out[x] = 0;
        return;
    }
    out[0] = out[1] = out[n - 2] = out[n - 1] = 0;
    for (int32_t x = 2; x < n - 2; x++)
        out[x] = (int16_t)(in[x - 2] + in[x + 2] + 4 * (in[x - 1] + in[x + 1]) + 6 * in[x]);
}

void dc_blur_image(const dc_image *img, uint8_t *out)
{
    int32_t w = img->width, h = img->height;
    for (int32_t y = 0; y < h; y++) {
        const uint8_t *src = dc_image_row(img, y);
        uint8_t *dst = out + (size_t)y * (size_t)w;
        for (int32_t x = 0; x < w; x++) {
            if (x < 2 || y < 2 || x >= w - 2 || y >= h - 2) {
                dst[x] = src[x];
                continue;
            }
            static const int32_t k[5] = {1, 4, 6, 4, 1};
            int32_t sum = 0;
            for (int32_t j = 0; j < 5; j++) {
                const uint8_t *r = dc_image_row(img, y - 2 + j);
                for (int32_t i = 0; i < 5; i++)
                    sum += k[j] * k[i] * r[x - 2 + i];
            }
            dst[x] = (uint8_t)((sum + 128) >> 8);
        }
    }
}
