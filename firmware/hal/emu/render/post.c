/* After coverage: optics blur, illumination, texture tables, sensor noise. */
#include <math.h>
#include <string.h>

#include "firmware/hal/emu/render/render_internal.h"
#include "firmware/hal/emu/render/splitmix.h"

#define DC_PI 3.14159265358979323846

/* Antiderivative of the standard normal cdf: Psi(z) = z Phi(z) + phi(z). */
static double psi(double z)
{
    static const double INV_SQRT2 = 0.70710678118654752440, INV_SQRT2PI = 0.39894228040143267794;
    return z * 0.5 * erfc(-z * INV_SQRT2) + INV_SQRT2PI * exp(-0.5 * z * z);
}

/* The pixel box blurred by G_sigma, B(x) = Phi((x + 1/2)/s) - Phi((x - 1/2)/s),
 * averaged over [x - h/2, x + h/2]. */
static double box_blur_cell(double x, double h, double sigma)
{
    double a = (x + 0.5 + 0.5 * h) / sigma, b = (x + 0.5 - 0.5 * h) / sigma;
    double c = (x - 0.5 + 0.5 * h) / sigma, d = (x - 0.5 - 0.5 * h) / sigma;
    return sigma / h * ((psi(a) - psi(b)) - (psi(c) - psi(d)));
}

void dc_render_blur_prepare(dc_renderer *r, double sigma, int32_t ss)
{
    r->blur_radius = 0;
    r->blur_ss = ss;
    if (!(sigma > 0.0))
        return;
    int32_t rad = (int32_t)ceil(4.0 * sigma) + 1;
    if (rad > DC_BLUR_MAX_RADIUS)
        rad = DC_BLUR_MAX_RADIUS;
    double h = 1.0 / ss, pix[DC_BLUR_TAPS];
    for (int32_t d = 0; d <= 2 * rad; d++)
        pix[d] = 0.0;
    for (int32_t a = 0; a < ss; a++) {
        double x = -0.5 + (a + 0.5) * h, col[DC_BLUR_TAPS], sum = 0.0;
        for (int32_t d = -rad; d <= rad; d++) {
            double v = box_blur_cell(d - x, h, sigma);
            sum += (col[d + rad] = v > 0.0 ? v : 0.0); /* rounding in the far tails */
        }
        /* The tails beyond 4 sigma (< 3.2e-5) are cut; renormalise so a
         * cell's light is kept exactly. */
        float *o = r->blur_cell + (size_t)a * DC_BLUR_TAPS;
        for (int32_t d = 0; d <= 2 * rad; d++) {
            o[d] = (float)(col[d] / sum);
            pix[d] += col[d] / sum / ss;
        }
        for (int32_t d = 2 * rad + 1; d < DC_BLUR_TAPS; d++)
            o[d] = 0.0f;
    }
    for (int32_t d = 0; d < DC_BLUR_TAPS; d++) {
        double t = 0.0;
        for (int32_t a = ss - 1; a >= 0; a--) {
            t += r->blur_cell[(size_t)a * DC_BLUR_TAPS + d];
            r->blur_tail[(size_t)a * DC_BLUR_TAPS + d] = (float)t;
        }
    }
    /* Symmetric by construction up to rounding; make it exact. */
    for (int32_t d = 0; d <= rad; d++) {
        double m = 0.5 * (pix[d] + pix[2 * rad - d]);
        r->blur_pixel[d] = r->blur_pixel[2 * rad - d] = (float)m;
    }
    r->blur_radius = rad;
}

/* Adds to line[0..ss) (stride st) the point masses that stand for a first
 * moment m at position k: m g'(x_k) = sum of weights times g at neighbouring
 * cells, by central differences (one-sided second order at the ends), so
 * the separable splat needs no derivative kernel. */
static inline void moment_to_masses(float *line, int32_t st, int32_t k, int32_t ss, float m)
{
    float q = m * (float)ss * 0.5f; /* m / (2 h) */
    if (ss == 2) {
        line[st] += 2.0f * q;
        line[0] -= 2.0f * q;
    } else if (k == 0) {
        line[0] -= 3.0f * q;
        line[st] += 4.0f * q;
        line[2 * st] -= q;
    } else if (k == ss - 1) {
        line[(size_t)k * st] += 3.0f * q;
        line[(size_t)(k - 1) * st] -= 4.0f * q;
        line[(size_t)(k - 2) * st] += q;
    } else {
        line[(size_t)(k + 1) * st] += q;
        line[(size_t)(k - 1) * st] -= q;
    }
}

/* o[0..n) += w k[0..n), n a multiple of 4 (written so that it vectorises). */
static inline void axpy4(float *restrict o, float w, const float *restrict k, int32_t n)
{
    for (int32_t d = 0; d < n; d += 4) {
        o[d] += w * k[d];
        o[d + 1] += w * k[d + 1];
        o[d + 2] += w * k[d + 2];
        o[d + 3] += w * k[d + 3];
    }
}

/* A border pixel's correction profile v[0..2 rad] (stride st, v[rad] on the
 * pixel) plus those of its copies beyond the image at distance k >= 1: on
 * the low border (copies below it) v[d] gathers v[d + k], on the high one
 * v[d - k], over the in-image side; on both (a one-pixel image) the pixel
 * takes the whole profile. */
static void fold_border(float *v, int32_t st, int32_t rad, int lo, int hi)
{
    if (lo && hi) {
        float t = 0.0f;
        for (int32_t d = 0; d <= 2 * rad; d++)
            t += v[(size_t)d * st];
        v[(size_t)rad * st] = t;
    } else if (lo) {
        for (int32_t d = 2 * rad - 1; d >= rad; d--)
            v[(size_t)d * st] += v[(size_t)(d + 1) * st];
    } else if (hi) {
        for (int32_t d = 1; d <= rad; d++)
            v[(size_t)d * st] += v[(size_t)(d - 1) * st];
    }
}

/* dst rows e (stride apart) += norm * the cell kernel times each sample
 * row's profile, summed over the ss sample rows (the splat's inner loop). */
static void add_cell_rows(float *dst, size_t stride, const float *cell, const float *s0, int32_t ss, int32_t taps,
                          int32_t np, float norm, int along_u)
{
    for (int32_t l = 0; l < ss; l++) {
        const float *k = cell + (size_t)l * DC_BLUR_TAPS, *src = s0 + (size_t)l * DC_BLUR_TAPS;
        if (along_u)
            for (int32_t e = 0; e < taps; e++)
                axpy4(dst + (size_t)e * stride, norm * k[e], src, np);
        else
            for (int32_t e = 0; e < taps; e++)
                axpy4(dst + (size_t)e * stride, norm * src[e], k, np);
    }
}

void dc_render_splat(dc_renderer *r, int32_t i, int32_t j, float mean)
{
    int32_t rad = r->blur_radius, ss = r->blur_ss, taps = 2 * rad + 1, np = (taps + 3) & ~3;
    int32_t w = r->cam.width, h = r->cam.height;
    if (rad == 0 || ss < 2)
        return; /* one cell: it is the pixel's mean, and its moment is left out */
    const float *cell = r->blur_cell;
    const float *cells = r->cells, *mu = r->cells_mu, *mv = r->cells_mv;
    /* Light of each cell relative to the pixel's mean, with the cut cells'
     * first moments turned into masses on their neighbours:
     * (mu g)' along u is the difference of the cells beside it. */
    float *delta = r->blur_delta;
    int32_t nc = ss * ss;
    for (int32_t n = 0; n < nc; n++)
        delta[n] = cells[n] - mean;
    for (int32_t b = 0; b < ss; b++)
        for (int32_t a = 0; a < ss; a++) {
            int32_t n = b * ss + a;
            if (mu[n] != 0.0f)
                moment_to_masses(delta + (size_t)b * ss, 1, a, ss, mu[n]);
            if (mv[n] != 0.0f)
                moment_to_masses(delta + a, ss, b, ss, mv[n]);
        }
    /* First pass, along whichever axis delta changes less often, summed by
     * parts: sum_a delta_a C(a) = sum_a (delta_a - delta_{a-1}) S(a) with
     * the suffix sums S(a) = sum_{a' >= a} C(a') (blur_tail), so runs of
     * equal cells cost nothing. */
    int32_t steps_u = 0, steps_v = 0;
    for (int32_t b = 0; b < ss; b++)
        for (int32_t a = 1; a < ss; a++) {
            steps_u += delta[b * ss + a] != delta[b * ss + a - 1];
            steps_v += delta[a * ss + b] != delta[(a - 1) * ss + b];
        }
    int along_u = steps_u <= steps_v;
    int32_t su = along_u ? 1 : ss, sl = along_u ? ss : 1; /* strides along the pass, between lines */
    const float *tail = r->blur_tail;
    float *s0 = r->blur_rows, *out = r->blur_out;
    for (int32_t l = 0; l < ss; l++) {
        float *o = s0 + (size_t)l * DC_BLUR_TAPS;
        const float *dl = delta + (size_t)l * sl;
        for (int32_t d = 0; d < np; d++)
            o[d] = 0.0f;
        float prev = 0.0f;
        for (int32_t a = 0; a < ss; a++) {
            float v = dl[(size_t)a * su];
            if (v != prev)
                axpy4(o, v - prev, tail + (size_t)a * DC_BLUR_TAPS, np);
            prev = v;
        }
    }
    /* Second pass: corr[e][d] += sum_l C(e, l) s[l][d] / ss^2 when the first
     * ran along u (s[l] is row l's profile across columns d), else
     * corr[e][d] += sum_l C(d, l) s[l][e] / ss^2 (s[l] is column l's profile
     * down the rows e). */
    float norm = 1.0f / (float)(ss * ss);
    int32_t x0 = i - rad, y0 = j - rad;
    if (x0 >= 0 && x0 + np <= w && y0 >= 0 && j + rad < h) {
        /* Inside the image: straight into the correction rows (the padding
         * columns add zeros). */
        add_cell_rows(r->corr + (size_t)y0 * w + x0, (size_t)w, cell, s0, ss, taps, np, norm, along_u);
        return;
    }
    for (int32_t e = 0; e < taps; e++)
        for (int32_t d = 0; d < np; d++)
            out[(size_t)e * DC_BLUR_TAPS + d] = 0.0f;
    add_cell_rows(out, DC_BLUR_TAPS, cell, s0, ss, taps, np, norm, along_u);
    /* Near the border, clipped: corrections beyond it are lost. The blur
     * repeats the border pixels beyond the image, so a pixel on the border
     * has copies there, whose corrections reach into the image as well: the
     * copies at offsets k >= 1 beyond it add out[.][d + k] (or d - k), which
     * folds the profile into its suffix (prefix) sums across the border. */
    if (i == 0 || i == w - 1)
        for (int32_t e = 0; e < taps; e++)
            fold_border(out + (size_t)e * DC_BLUR_TAPS, 1, rad, i == 0, i == w - 1);
    if (j == 0 || j == h - 1)
        for (int32_t d = 0; d < taps; d++)
            fold_border(out + d, DC_BLUR_TAPS, rad, j == 0, j == h - 1);
    int32_t d0 = x0 < 0 ? -x0 : 0, d1 = x0 + taps > w ? w - x0 : taps;
    for (int32_t e = 0; e < taps; e++) {
        int32_t y = y0 + e;
        if (y < 0 || y >= h)
            continue;
        float *o = r->corr + (size_t)y * w;
        const float *src = out + (size_t)e * DC_BLUR_TAPS;
        for (int32_t d = d0; d < d1; d++)
            o[x0 + d] += src[d];
    }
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

/* The next run [*tx0, *tx1) of neighbouring tiles of tile row ty that need
 * the blur, searched from *tx1 on: 1, or 0 when the row has no more. Start
 * with *tx1 = 0. */
static int next_blur_run(const dc_renderer *r, int32_t ty, int32_t rad, int32_t *tx0, int32_t *tx1)
{
    int32_t ptx = r->rays.ptx, tx = *tx1;
    while (tx < ptx && !tile_needs_blur(r, tx, ty, rad))
        tx++;
    if (tx >= ptx)
        return 0;
    int32_t end = tx + 1;
    while (end < ptx && tile_needs_blur(r, end, ty, rad))
        end++;
    *tx0 = tx;
    *tx1 = end;
    return 1;
}

/* o[0..n) += w k[0..n), four at a time so that it vectorises. */
static inline void axpy_n(float *restrict o, float w, const float *restrict k, int32_t n)
{
    int32_t d = 0;
    for (; d + 4 <= n; d += 4) {
        o[d] += w * k[d];
        o[d + 1] += w * k[d + 1];
        o[d + 2] += w * k[d + 2];
        o[d + 3] += w * k[d + 3];
    }
    for (; d < n; d++)
        o[d] += w * k[d];
}

/* o = a + c and c = 0 over n values. */
static void add_and_clear(float *restrict o, const float *restrict a, float *restrict c, int32_t n)
{
    for (int32_t x = 0; x < n; x++)
        o[x] = a[x] + c[x];
    memset(c, 0, sizeof(float) * (size_t)n);
}

void dc_render_blur(dc_renderer *r)
{
    int32_t rad = r->blur_radius;
    if (rad == 0)
        return;
    const float *k = r->blur_pixel;
    int32_t w = r->cam.width, h = r->cam.height, pty = r->rays.pty;
    float *img = r->scene, *tmp = r->tmp, *corr = r->corr;
    /* Vertical pass into tmp over each run of neighbouring tiles that need
     * it, widened by the radius so the horizontal pass finds its inputs;
     * borders repeat the edge pixel. */
    for (int32_t ty = 0; ty < pty; ty++)
        for (int32_t tx = 0, tx1 = 0; next_blur_run(r, ty, rad, &tx, &tx1);) {
            int32_t x0 = clampi(tx * DC_RENDER_TILE - rad, 0, w), x1 = clampi(tx1 * DC_RENDER_TILE + rad, 0, w);
            int32_t y0 = ty * DC_RENDER_TILE, y1 = clampi(y0 + DC_RENDER_TILE, 0, h);
            for (int32_t y = y0; y < y1; y++) {
                float *o = tmp + (size_t)y * w + x0;
                for (int32_t x = 0; x < x1 - x0; x++)
                    o[x] = 0.0f;
                for (int32_t d = 0; d <= 2 * rad; d++)
                    axpy_n(o, k[d], img + (size_t)clampi(y - rad + d, 0, h - 1) * w + x0, x1 - x0);
            }
        }
    /* Horizontal pass back into the scene, plus the supersampled pixels'
     * corrections (which only reach tiles that need the blur: a tile with a
     * supersampled pixel is not uniform, and the radius is at most a tile or
     * every tile is blurred). Runs of neighbouring tiles at once. */
    float *line = r->blur_line, *acc = r->blur_line + w + 2 * DC_BLUR_MAX_RADIUS;
    for (int32_t ty = 0; ty < pty; ty++)
        for (int32_t tx = 0, tx1 = 0; next_blur_run(r, ty, rad, &tx, &tx1);) {
            int32_t x0 = tx * DC_RENDER_TILE, x1 = clampi(tx1 * DC_RENDER_TILE, 0, w), n = x1 - x0;
            int32_t y0 = ty * DC_RENDER_TILE, y1 = clampi(y0 + DC_RENDER_TILE, 0, h);
            int inner = x0 - rad >= 0 && x1 + rad <= w;
            for (int32_t y = y0; y < y1; y++) {
                const float *src = tmp + (size_t)y * w, *in = src + (inner ? x0 - rad : 0);
                if (!inner) { /* the row around the run, borders repeated */
                    for (int32_t x = 0; x < n + 2 * rad; x++)
                        line[x] = src[clampi(x0 - rad + x, 0, w - 1)];
                    in = line;
                }
                for (int32_t x = 0; x < n; x++)
                    acc[x] = 0.0f;
                for (int32_t d = 0; d <= 2 * rad; d++)
                    axpy_n(acc, k[d], in + d, n);
                add_and_clear(img + (size_t)y * w + x0, acc, corr + (size_t)y * w + x0, n);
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
        wave[n] = 2.0 * DC_PI / (15.0 + 105.0 * dc_splitmix_uniform(&st)); /* wavelengths 15..120 px */
        phase[n] = 2.0 * DC_PI * dc_splitmix_uniform(&st);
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
    double dir = 2.0 * DC_PI * dc_splitmix_uniform(&st);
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
                uint64_t bits = dc_splitmix64(&st);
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

void dc_render_finish_float(const dc_renderer *r, float *out)
{
    int32_t w = r->cam.width, h = r->cam.height;
    const float *ct = r->col_tables, *rt = r->row_tables;
    for (int32_t j = 0; j < h; j++) {
        const float *src = r->scene + (size_t)j * w;
        float *o = out + (size_t)j * w;
        float gj = rt[2 * h + j], vj = rt[3 * h + j];
        for (int32_t i = 0; i < w; i++)
            o[i] = src[i] * (ct[2 * w + i] + gj) * (ct[3 * w + i] + vj);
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
