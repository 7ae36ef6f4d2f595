/* Test-side synthetic dot images for the vision tests: ellipses rendered by
 * supersampled pixel coverage, then Gaussian blur, uneven light and noise.
 * Independent of the detector's code; floating point is fine here. The
 * vision tests are linked without libm, so the few functions needed are
 * written out. */
#ifndef DC_TEST_BLOBS_SYNTH_H
#define DC_TEST_BLOBS_SYNTH_H

#include <stdint.h>
#include <stdlib.h>

#define SYN_PI 3.14159265358979323846

static inline double syn_sqrt(double v)
{
    if (v <= 0)
        return 0;
    double r = v > 1 ? v : 1;
    for (int i = 0; i < 60; i++)
        r = 0.5 * (r + v / r);
    return r;
}

static inline double syn_exp(double v)
{
    int k = 0; /* exp(v) = exp(v / 2^k)^(2^k) */
    while (v > 0.5 || v < -0.5) {
        v /= 2;
        k++;
    }
    double term = 1, sum = 1;
    for (int i = 1; i < 20; i++) {
        term *= v / i;
        sum += term;
    }
    while (k-- > 0)
        sum *= sum;
    return sum;
}

static inline double syn_sin(double v)
{
    while (v > SYN_PI)
        v -= 2 * SYN_PI;
    while (v < -SYN_PI)
        v += 2 * SYN_PI;
    double term = v, sum = v;
    for (int i = 1; i < 16; i++) {
        term *= -v * v / ((2 * i) * (2 * i + 1));
        sum += term;
    }
    return sum;
}

static inline double syn_cos(double v) { return syn_sin(v + SYN_PI / 2); }
static inline double syn_abs(double v) { return v < 0 ? -v : v; }

/* How far apart two ellipse angles are, in degrees: an ellipse turned by
 * 180 degrees is the same ellipse. */
static inline double syn_angle_error(double got, double want)
{
    double d = got - want;
    while (d > 90)
        d -= 180;
    while (d < -90)
        d += 180;
    return syn_abs(d);
}
static inline double syn_floor(double v)
{
    double t = (double)(long long)v;
    return t > v ? t - 1 : t;
}

typedef struct {
    uint64_t state;
} syn_rng;

static inline double syn_uniform(syn_rng *r)
{
    r->state = r->state * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(r->state >> 11) / 9007199254740992.0;
}

/* Irwin-Hall: the sum of 12 uniforms minus 6 is close enough to N(0, 1). */
static inline double syn_gauss(syn_rng *r)
{
    double s = 0;
    for (int i = 0; i < 12; i++)
        s += syn_uniform(r);
    return s - 6;
}

typedef struct {
    double cx, cy, a, b, theta; /* centre (pixel centres at integers), semi-axes, rotation (rad) */
} syn_ellipse;

typedef struct {
    double background, foreground; /* grey levels outside and inside the ellipses */
    double blur_sigma;             /* Gaussian blur, px (0: none) */
    double noise_sigma;            /* additive Gaussian noise, grey levels */
    double light_gradient;         /* relative brightness change across the width (uneven light) */
    uint64_t seed;
} syn_scene;

static inline int syn_inside(const syn_ellipse *e, double c, double s, double px, double py)
{
    double dx = px - e->cx, dy = py - e->cy;
    double u = dx * c + dy * s, v = -dx * s + dy * c;
    return (u * u) / (e->a * e->a) + (v * v) / (e->b * e->b) <= 1.0;
}

/* One pass of the separable blur, along x or (along_y) y: out = in
 * convolved with kern (2 r + 1 taps), the edge pixels repeated beyond it. */
static inline void syn_blur_pass(const double *in, double *out, int w, int h, int along_y, const double *kern, int r)
{
    int n = along_y ? h : w;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            int at = along_y ? y : x;
            double a = 0;
            for (int i = -r; i <= r; i++) {
                int j = at + i < 0 ? 0 : (at + i >= n ? n - 1 : at + i);
                a += kern[i + r] * in[along_y ? (long)j * w + x : (long)y * w + j];
            }
            out[(long)y * w + x] = a;
        }
}

/* Renders into img (w x h, stride w). Returns 0, or -1 when out of memory. */
static inline int syn_render(uint8_t *img, int w, int h, const syn_ellipse *ell, int n, const syn_scene *sc)
{
    double *f = malloc(sizeof(double) * (size_t)w * (size_t)h);
    double *t = malloc(sizeof(double) * (size_t)w * (size_t)h);
    if (f == NULL || t == NULL) {
        free(f);
        free(t);
        return -1;
    }
    for (long i = 0; i < (long)w * h; i++)
        f[i] = sc->background;
    const int ss = 16;
    for (int k = 0; k < n; k++) {
        const syn_ellipse *e = &ell[k];
        double c = syn_cos(e->theta), s = syn_sin(e->theta);
        int x0 = (int)syn_floor(e->cx - e->a - 2), x1 = (int)(e->cx + e->a + 2);
        int y0 = (int)syn_floor(e->cy - e->a - 2), y1 = (int)(e->cy + e->a + 2);
        for (int y = y0 < 0 ? 0 : y0; y <= y1 && y < h; y++) {
            for (int x = x0 < 0 ? 0 : x0; x <= x1 && x < w; x++) {
                /* Supersample only pixels whose corners disagree. */
                int corners = syn_inside(e, c, s, x - 0.5, y - 0.5) + syn_inside(e, c, s, x + 0.5, y - 0.5) +
                              syn_inside(e, c, s, x - 0.5, y + 0.5) + syn_inside(e, c, s, x + 0.5, y + 0.5);
                double dx = x - e->cx, dy = y - e->cy;
                double u = dx * c + dy * s, v = -dx * s + dy * c;
                double rho = syn_sqrt((u * u) / (e->a * e->a) + (v * v) / (e->b * e->b));
                double cover;
                if ((corners == 0 || corners == 4) && syn_abs(rho - 1) * e->b > 1.0) {
                    cover = corners == 4 ? 1 : 0;
                } else {
                    /* An n-rooks pattern (every sample in its own column and
                     * row) resolves axis-aligned edges to 1/ss^2 px, not 1/ss. */
                    int in = 0, count = ss * ss;
                    for (int q = 0; q < count; q++)
                        in += syn_inside(e, c, s, x - 0.5 + (q + 0.5) / count,
                                         y - 0.5 + ((q * 101) % count + 0.5) / count);
                    cover = in / (double)count;
                }
                long p = (long)y * w + x;
                f[p] = f[p] * (1 - cover) + sc->foreground * cover;
            }
        }
    }
    if (sc->blur_sigma > 0) {
        int r = (int)(3 * sc->blur_sigma + 1);
        double kern[64], sum = 0;
        if (r > 31)
            r = 31;
        for (int i = -r; i <= r; i++)
            sum += kern[i + r] = syn_exp(-(double)(i * i) / (2 * sc->blur_sigma * sc->blur_sigma));
        for (int i = 0; i <= 2 * r; i++)
            kern[i] /= sum;
        syn_blur_pass(f, t, w, h, 0, kern, r);
        syn_blur_pass(t, f, w, h, 1, kern, r);
    }
    syn_rng rng = {sc->seed * 2654435761u + 1};
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            double light = 1 + sc->light_gradient * ((double)x / w - 0.5);
            double v = f[(long)y * w + x] * light + sc->noise_sigma * syn_gauss(&rng);
            v = syn_floor(v + 0.5);
            img[(long)y * w + x] = (uint8_t)(v < 0 ? 0 : (v > 255 ? 255 : v));
        }
    free(f);
    free(t);
    return 0;
}

#endif
