#include "firmware/vision/sobel.h"

#include "firmware/vision/blur.h"

/* The row kernels are plain loops that the compiler vectorises. On x86-64
 * GCC also builds an AVX2 copy, picked at load time when the CPU has it
 * (twice the lanes of the SSE2 baseline); elsewhere, e.g. on the camera's
 * aarch64, the default build is the only one. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__)
#define DC_WIDE_VECTORS __attribute__((target_clones("avx2", "default")))
#else
#define DC_WIDE_VECTORS
#endif

/* Both vertical passes in one sweep over the five source rows. */
static inline void vertical_passes(const uint8_t *const rows[5], int32_t n, int16_t *restrict smooth,
                            int16_t *restrict deriv)
{
    const uint8_t *restrict r0 = rows[0], *restrict r1 = rows[1], *restrict r2 = rows[2];
    const uint8_t *restrict r3 = rows[3], *restrict r4 = rows[4];
    for (int32_t x = 0; x < n; x++) {
        int16_t a = r0[x], b = r1[x], c = r2[x], d = r3[x], e = r4[x];
        smooth[x] = (int16_t)(a + e + 4 * (b + d) + 6 * c);
        deriv[x] = (int16_t)(2 * (d - b) + (e - a));
    }
}

/* Gradient at column x (1 or w - 2) of the vertical sums s, d, with the
 * columns past the frame's edge replicated from its outermost one. */
static void edge_column(const int16_t *s, const int16_t *d, int32_t w, int32_t x, int16_t *gx, int16_t *gy,
                        uint32_t *mag2)
{
    int32_t i[5];
    for (int32_t k = 0; k < 5; k++) {
        int32_t c = x - 2 + k;
        i[k] = c < 0 ? 0 : (c >= w ? w - 1 : c);
    }
    int16_t hx = (int16_t)(2 * (s[i[3]] - s[i[1]]) + (s[i[4]] - s[i[0]]));
    int16_t hy = (int16_t)(d[i[0]] + d[i[4]] + 4 * (d[i[1]] + d[i[3]]) + 6 * d[i[2]]);
    gx[x] = hx;
    gy[x] = hy;
    mag2[x] = (uint32_t)((int32_t)hx * hx + (int32_t)hy * hy);
}

/* The rows' gradient inside the 2-px band the kernels need. No call leaves
 * it: GCC 12 then lets an AVX2 clone return without vzeroupper, which cost
 * every later SSE loop of the frame a false dependency (the whole detector
 * measured 1.6x slower, for the same instructions). */
DC_WIDE_VECTORS static void interior_row(const uint8_t *const rows[5], int32_t w, const dc_sobel_scratch *scratch,
                                         int16_t *gx_out, int16_t *gy_out, uint32_t *mag2_out)
{
    const int16_t *restrict s = scratch->smooth;
    const int16_t *restrict d = scratch->deriv;
    vertical_passes(rows, w, scratch->smooth, scratch->deriv);
    int16_t *restrict gx = gx_out;
    int16_t *restrict gy = gy_out;
    uint32_t *restrict mag2 = mag2_out;
    gx[0] = gx[1] = gx[w - 2] = gx[w - 1] = 0;
    gy[0] = gy[1] = gy[w - 2] = gy[w - 1] = 0;
    mag2[0] = mag2[1] = mag2[w - 2] = mag2[w - 1] = 0;
    for (int32_t x = 2; x < w - 2; x++) {
        int16_t hx = (int16_t)(2 * (s[x + 1] - s[x - 1]) + (s[x + 2] - s[x - 2]));
        int16_t hy = (int16_t)(d[x - 2] + d[x + 2] + 4 * (d[x - 1] + d[x + 1]) + 6 * d[x]);
        gx[x] = hx;
        gy[x] = hy;
        mag2[x] = (uint32_t)((int32_t)hx * hx + (int32_t)hy * hy);
    }
}

void dc_sobel_row(const dc_image *img, int32_t y, const dc_sobel_scratch *scratch, int16_t *gx, int16_t *gy,
                  uint32_t *mag2)
{
    int32_t w = img->width, h = img->height;
    const uint8_t *rows[5];
    for (int32_t k = 0; k < 5; k++) { /* rows past the frame's edge replicate its outermost one */
        int32_t r = y - 2 + k;
        rows[k] = dc_image_row(img, r < 0 ? 0 : (r >= h ? h - 1 : r));
    }
    interior_row(rows, w, scratch, gx, gy, mag2);
    edge_column(scratch->smooth, scratch->deriv, w, 1, gx, gy, mag2);
    edge_column(scratch->smooth, scratch->deriv, w, w - 2, gx, gy, mag2);
}

void dc_sobel_at(const dc_image *img, int32_t x, int32_t y, int32_t *gx, int32_t *gy)
{
    /* Column sums of the 5x5 window: smoothing and derivative, both vertical. */
    int32_t s[5], d[5];
    const uint8_t *r0 = dc_image_row(img, y - 2) + x - 2;
    const uint8_t *r1 = dc_image_row(img, y - 1) + x - 2;
    const uint8_t *r2 = dc_image_row(img, y) + x - 2;
    const uint8_t *r3 = dc_image_row(img, y + 1) + x - 2;
    const uint8_t *r4 = dc_image_row(img, y + 2) + x - 2;
    for (int32_t i = 0; i < 5; i++) {
        s[i] = r0[i] + r4[i] + 4 * (r1[i] + r3[i]) + 6 * r2[i];
        d[i] = 2 * (r3[i] - r1[i]) + (r4[i] - r0[i]);
    }
    *gx = 2 * (s[3] - s[1]) + (s[4] - s[0]);
    *gy = d[0] + d[4] + 4 * (d[1] + d[3]) + 6 * d[2];
}
