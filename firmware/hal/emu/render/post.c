/* After coverage: optics blur, illumination, texture tables, sensor noise. */
#include <math.h>
#include <string.h>

#include "firmware/hal/emu/render/render_internal.h"

#define DC_PI 3.14159265358979323846
#define MAX_RADIUS 64

static uint64_t splitmix64(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double uniform01(uint64_t *state) { return (double)(splitmix64(state) >> 11) * (1.0 / 9007199254740992.0); }

/* Kernel of 2 radius + 1 taps whose discrete variance is exactly sigma^2:
 * the width of the sampled Gaussian is found by bisection, because for
 * small sigma a plainly sampled Gaussian is much narrower than asked. */
static int32_t blur_kernel(double sigma, float *k)
{
    int32_t radius = (int32_t)ceil(4.0 * sigma);
    if (radius < 1)
        radius = 1;
    if (radius > MAX_RADIUS)
        radius = MAX_RADIUS;
    double lo = 0.01, hi = 4.0 * sigma + 1.0, taps[2 * MAX_RADIUS + 1];
    for (int it = 0; it < 100; it++) {
        double s = 0.5 * (lo + hi), sum = 0.0, var = 0.0;
        for (int32_t n = -radius; n <= radius; n++) {
            taps[n + radius] = exp(-(double)n * n / (2.0 * s * s));
            sum += taps[n + radius];
            var += (double)n * n * taps[n + radius];
        }
        if (var / sum < sigma * sigma)
            lo = s;
        else
            hi = s;
    }
    double s = 0.5 * (lo + hi), sum = 0.0;
    for (int32_t n = -radius; n <= radius; n++)
        sum += (taps[n + radius] = exp(-(double)n * n / (2.0 * s * s)));
    for (int32_t n = 0; n <= 2 * radius; n++)
        k[n] = (float)(taps[n] / sum);
    return radius;
}

static inline int32_t clampi(int32_t v, int32_t lo, int32_t hi) { return v < lo ? lo : v > hi ? hi : v; }

static int tile_needs_blur(const dc_renderer *r, int32_t tx, int32_t ty, int32_t rad)
{
    int32_t ptx = r->rays.ptx, pty = r->rays.pty;
    size_t me = (size_t)ty * ptx + tx;
    if (rad > DC_RENDER_TILE || !r->tile_uniform[me])
        return 1;
    for (int32_t dy = -1; dy <= 1; dy++)
        for (int32_t dx = -1; dx <= 1; dx++) {
            int32_t nx = tx + dx, ny = ty + dy;
            if (nx < 0 || ny < 0 || nx >= ptx || ny >= pty)
                continue; /* the border repeats this tile's own pixels */
            size_t o = (size_t)ny * ptx + nx;
            if (!r->tile_uniform[o] || r->tile_value[o] != r->tile_value[me])
                return 1;
        }
    return 0;
}

void dc_render_blur(dc_renderer *r, double sigma)
{
    if (!(sigma > 0.0))
        return;
    float k[2 * MAX_RADIUS + 1];
    int32_t rad = blur_kernel(sigma, k);
    int32_t w = r->cam.width, h = r->cam.height, ptx = r->rays.ptx, pty = r->rays.pty;
    float *img = r->scene, *tmp = r->tmp;
    /* Vertical pass into tmp over each tile that needs it, widened by the
     * radius so the horizontal pass finds its inputs; borders repeat the
     * edge pixel. */
    for (int32_t ty = 0; ty < pty; ty++)
        for (int32_t tx = 0; tx < ptx; tx++) {
            if (!tile_needs_blur(r, tx, ty, rad))
                continue;
            int32_t x0 = clampi(tx * DC_RENDER_TILE - rad, 0, w), x1 = clampi((tx + 1) * DC_RENDER_TILE + rad, 0, w);
            int32_t y0 = ty * DC_RENDER_TILE, y1 = clampi(y0 + DC_RENDER_TILE, 0, h);
            for (int32_t y = y0; y < y1; y++) {
                float *o = tmp + (size_t)y * w;
                const float *src0 = img + (size_t)clampi(y - rad, 0, h - 1) * w;
                for (int32_t x = x0; x < x1; x++)
                    o[x] = k[0] * src0[x];
                for (int32_t d = 1; d <= 2 * rad; d++) {
                    const float *src = img + (size_t)clampi(y - rad + d, 0, h - 1) * w;
                    float kd = k[d];
                    for (int32_t x = x0; x < x1; x++)
                        o[x] += kd * src[x];
                }
            }
        }
    /* Horizontal pass back into the scene. */
    for (int32_t ty = 0; ty < pty; ty++)
        for (int32_t tx = 0; tx < ptx; tx++) {
            if (!tile_needs_blur(r, tx, ty, rad))
                continue;
            int32_t x0 = tx * DC_RENDER_TILE, x1 = clampi(x0 + DC_RENDER_TILE, 0, w);
            int32_t y0 = ty * DC_RENDER_TILE, y1 = clampi(y0 + DC_RENDER_TILE, 0, h);
            int inner = x0 - rad >= 0 && x1 + rad <= w;
            for (int32_t y = y0; y < y1; y++) {
                const float *src = tmp + (size_t)y * w;
                float *o = img + (size_t)y * w;
                for (int32_t x = x0; x < x1; x++) {
                    float acc = 0.0f;
                    if (inner)
                        for (int32_t d = 0; d <= 2 * rad; d++)
                            acc += k[d] * src[x - rad + d];
                    else
                        for (int32_t d = 0; d <= 2 * rad; d++)
                            acc += k[d] * src[clampi(x - rad + d, 0, w - 1)];
                    o[x] = acc;
                }
            }
        }
}

/* Tables: columns hold texture A(i), C(i) and light G(i), V(i); rows hold
 * B(j), D(j), G(j), V(j), so that
 *   texture(i, j) = A(i) + B(j) + C(i) D(j)
 *   light(i, j)   = (G(i) + G(j)) (V(i) + V(j))
 * i.e. a linear gradient times a quadratic vignetting, both smooth. */
void dc_render_fields(dc_renderer *r, const dc_render_params *p)
{
    int32_t w = r->cam.width, h = r->cam.height;
    float *ct = r->col_tables, *rt = r->row_tables;
    uint64_t st = p->seed ^ 0x5DEECE66Dull;
    double wave[8], phase[8];
    for (int n = 0; n < 8; n++) {
        wave[n] = 2.0 * DC_PI / (15.0 + 105.0 * uniform01(&st)); /* wavelengths 15..120 px */
        phase[n] = 2.0 * DC_PI * uniform01(&st);
    }
    double amp = p->texture * 0.3;
    for (int32_t i = 0; i < w; i++) {
        ct[i] = (float)(amp * (sin(wave[0] * i + phase[0]) + 0.5 * sin(wave[1] * i + phase[1])));
        ct[w + i] = (float)(amp * (sin(wave[2] * i + phase[2]) + 0.5 * sin(wave[3] * i + phase[3])));
    }
    for (int32_t j = 0; j < h; j++) {
        rt[j] = (float)(amp * (sin(wave[4] * j + phase[4]) + 0.5 * sin(wave[5] * j + phase[5])));
        rt[h + j] = (float)(sin(wave[6] * j + phase[6]) + 0.5 * sin(wave[7] * j + phase[7]));
    }
    /* Light: gradient of +-light/2 across the image in a seeded direction,
     * vignetting falling to 1 - light/2 in the corners. */
    double dir = 2.0 * DC_PI * uniform01(&st);
    double half = 0.5 * (w > h ? w : h);
    double gx = 0.5 * p->light * cos(dir) / half, gy = 0.5 * p->light * sin(dir) / half;
    double cu = 0.5 * (w - 1), cv = 0.5 * (h - 1);
    double corner2 = cu * cu + cv * cv;
    double vig = 0.5 * p->light / (corner2 > 0.0 ? corner2 : 1.0);
    for (int32_t i = 0; i < w; i++) {
        ct[2 * w + i] = (float)(1.0 + gx * (i - cu));
        ct[3 * w + i] = (float)(1.0 - vig * (i - cu) * (i - cu));
    }
    for (int32_t j = 0; j < h; j++) {
        rt[2 * h + j] = (float)(gy * (j - cv));
        rt[3 * h + j] = (float)(-vig * (j - cv) * (j - cv));
    }
}

void dc_render_finish(const dc_renderer *r, const dc_render_params *p, uint8_t *out, int32_t stride)
{
    int32_t w = r->cam.width, h = r->cam.height;
    const float *ct = r->col_tables, *rt = r->row_tables;
    const float *nt = r->noise_table;
    float sigma = (float)p->noise_sigma;
    uint64_t st = (p->noise_seed != 0 ? p->noise_seed : p->seed) * 0xD1B54A32D192ED03ull + 0x8CB92BA72F3D8DD7ull;
    float noise[DC_EMU_CAMERA_MAX_SIDE + 4];
    for (int32_t j = 0; j < h; j++) {
        const float *src = r->scene + (size_t)j * w;
        uint8_t *o = out + (size_t)j * stride;
        if (sigma > 0.0f) {
            for (int32_t i = 0; i < w; i += 4) {
                uint64_t bits = splitmix64(&st);
                noise[i] = sigma * nt[bits & 0xFFFF];
                noise[i + 1] = sigma * nt[(bits >> 16) & 0xFFFF];
                noise[i + 2] = sigma * nt[(bits >> 32) & 0xFFFF];
                noise[i + 3] = sigma * nt[bits >> 48];
            }
        } else {
            memset(noise, 0, sizeof(float) * (size_t)w);
        }
        float gj = rt[2 * h + j], vj = rt[3 * h + j];
        for (int32_t i = 0; i < w; i++) {
            float v = src[i] * (ct[2 * w + i] + gj) * (ct[3 * w + i] + vj) + noise[i];
            v = v < 0.0f ? 0.0f : v > 255.0f ? 255.0f : v;
            o[i] = (uint8_t)(v + 0.5f);
        }
    }
}

/* Quantiles of the standard normal at (n + 1/2) / N: inverse of erfc by
 * Newton from a logistic start, then rescaled to unit variance so the noise
 * sigma is exact. */
void dc_emu_noise_table_init(float *table)
{
    double var = 0.0;
    static const double SQRT2 = 1.41421356237309504880;
    for (int32_t n = 0; n < DC_NOISE_TABLE_SIZE / 2; n++) {
        double q = (n + 0.5) / DC_NOISE_TABLE_SIZE; /* lower tail probability */
        double z = log(q / (1.0 - q)) / 1.702;       /* logistic approximation */
        for (int it = 0; it < 60; it++) {
            double cdf = 0.5 * erfc(-z / SQRT2);
            double pdf = exp(-0.5 * z * z) / sqrt(2.0 * DC_PI);
            double step = (cdf - q) / pdf;
            if (step > 1.0)
                step = 1.0;
            if (step < -1.0)
                step = -1.0;
            z -= step;
            if (fabs(step) < 1e-14)
                break;
        }
        table[n] = (float)z;
        table[DC_NOISE_TABLE_SIZE - 1 - n] = (float)-z;
        var += 2.0 * z * z;
    }
    float scale = (float)(1.0 / sqrt(var / DC_NOISE_TABLE_SIZE));
    for (int32_t n = 0; n < DC_NOISE_TABLE_SIZE; n++)
        table[n] *= scale;
}
