#include "firmware/hal/emu/render/ellipse_fit.h"

#include <math.h>

#define NCOEF 5
#define DC_PI 3.14159265358979323846

/* x[from..n) -= 2 (w.x / |w|^2) w: the Householder reflection of x in w
 * (w's entries before from are not used). */
static void reflect(const double *w, double wnorm2, double *x, size_t from, size_t n)
{
    double dot = 0.0;
    for (size_t i = from; i < n; i++)
        dot += w[i] * x[i];
    double f = 2.0 * dot / wnorm2;
    for (size_t i = from; i < n; i++)
        x[i] -= f * w[i];
}

/* Solves min |M c - b| for an n x 5 matrix (column-major, overwritten) by
 * Householder QR. Returns 0, or -1 when M is rank deficient. */
static int solve_least_squares(double *m, double *b, size_t n, double c[NCOEF])
{
    double diag[NCOEF];
    double scale = 0.0;
    for (int j = 0; j < NCOEF; j++) {
        double *col = m + (size_t)j * n;
        double norm = 0.0;
        for (size_t i = (size_t)j; i < n; i++)
            norm += col[i] * col[i];
        norm = sqrt(norm);
        if (j == 0)
            scale = norm;
        if (!(norm > 1e-12 * scale))
            return -1;
        double alpha = col[j] > 0.0 ? -norm : norm;
        col[j] -= alpha; /* col[j..] is now the Householder vector w */
        double wnorm2 = 0.0;
        for (size_t i = (size_t)j; i < n; i++)
            wnorm2 += col[i] * col[i];
        for (int k = j + 1; k < NCOEF; k++)
            reflect(col, wnorm2, m + (size_t)k * n, (size_t)j, n);
        reflect(col, wnorm2, b, (size_t)j, n);
        diag[j] = alpha;
    }
    for (int j = NCOEF - 1; j >= 0; j--) {
        double s = b[j];
        for (int k = j + 1; k < NCOEF; k++)
            s -= m[(size_t)k * n + (size_t)j] * c[k];
        c[j] = s / diag[j];
    }
    return 0;
}

int dc_emu_ellipse_fit(const double *u, const double *v, size_t n, dc_emu_ellipse *out)
{
    double m[NCOEF * DC_EMU_ELLIPSE_FIT_MAX_POINTS];
    double b[DC_EMU_ELLIPSE_FIT_MAX_POINTS];
    if (u == NULL || v == NULL || out == NULL || n < 5 || n > DC_EMU_ELLIPSE_FIT_MAX_POINTS)
        return -1;
    double mu = 0.0, mv = 0.0;
    for (size_t i = 0; i < n; i++) {
        mu += u[i];
        mv += v[i];
    }
    mu /= (double)n;
    mv /= (double)n;
    double ss = 0.0;
    for (size_t i = 0; i < n; i++)
        ss += (u[i] - mu) * (u[i] - mu) + (v[i] - mv) * (v[i] - mv);
    double s = sqrt(ss / (double)n);
    if (!(s > 0.0) || !isfinite(s))
        return -1;
    for (size_t i = 0; i < n; i++) {
        double x = (u[i] - mu) / s, y = (v[i] - mv) / s;
        m[i] = x * x;
        m[n + i] = x * y;
        m[2 * n + i] = y * y;
        m[3 * n + i] = x;
        m[4 * n + i] = y;
        b[i] = 1.0;
    }
    double c[NCOEF];
    if (solve_least_squares(m, b, n, c) != 0)
        return -1;
    double A = c[0], B = c[1], C = c[2], D = c[3], E = c[4];
    double det = 4.0 * A * C - B * B;
    if (!(det > 0.0))
        return -1;
    double x0 = (B * E - 2.0 * C * D) / det;
    double y0 = (B * D - 2.0 * A * E) / det;
    double f0 = 0.5 * (D * x0 + E * y0) - 1.0; /* conic value at the centre */
    double mean = 0.5 * (A + C);
    double half = sqrt(0.25 * (A - C) * (A - C) + 0.25 * B * B);
    double lam_small = mean - half, lam_big = mean + half;
    if (!(lam_small > 0.0) || !(f0 < 0.0))
        return -1;
    out->cu = mu + s * x0;
    out->cv = mv + s * y0;
    out->major = 2.0 * s * sqrt(-f0 / lam_small);
    out->minor = 2.0 * s * sqrt(-f0 / lam_big);
    double angle = 0.5 * atan2(-B, C - A) * (180.0 / DC_PI);
    if (angle < 0.0)
        angle += 180.0;
    if (angle >= 180.0)
        angle -= 180.0;
    out->angle_deg = angle;
    return 0;
}
