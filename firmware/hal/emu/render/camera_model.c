#include "firmware/hal/emu/render/camera_model.h"

#include <math.h>
#include <stdio.h>

static int fail(char *err, size_t cap, const char *msg)
{
    if (err != NULL && cap > 0)
        snprintf(err, cap, "%s", msg);
    return -1;
}

int dc_emu_camera_validate(const dc_emu_camera *cam, char *err, size_t err_cap)
{
    if (cam == NULL)
        return fail(err, err_cap, "camera is missing");
    if (cam->width < 1 || cam->height < 1 || cam->width > DC_EMU_CAMERA_MAX_SIDE || cam->height > DC_EMU_CAMERA_MAX_SIDE)
        return fail(err, err_cap, "camera width and height must be 1..16384");
    if (!(isfinite(cam->fx) && isfinite(cam->fy) && cam->fx > 0.0 && cam->fy > 0.0))
        return fail(err, err_cap, "camera fx and fy must be finite and positive");
    if (!(isfinite(cam->cx) && isfinite(cam->cy) && isfinite(cam->skew)))
        return fail(err, err_cap, "camera cx, cy and skew must be finite");
    if (cam->dist_count != 0 && cam->dist_count != 4 && cam->dist_count != 5 && cam->dist_count != 8)
        return fail(err, err_cap, "camera dist must have 0, 4, 5 or 8 coefficients");
    for (int i = 0; i < 8; i++) {
        if (!isfinite(cam->dist[i]))
            return fail(err, err_cap, "camera dist coefficients must be finite");
        if (i >= cam->dist_count && cam->dist[i] != 0.0)
            return fail(err, err_cap, "camera dist coefficients past dist_count must be 0");
    }
    return 0;
}

void dc_emu_rodrigues(const double rvec[3], double R[9])
{
    double th2 = rvec[0] * rvec[0] + rvec[1] * rvec[1] + rvec[2] * rvec[2];
    double th = sqrt(th2);
    /* R = I + a [r]x + b [r]x^2 with a = sin(th)/th, b = (1 - cos th)/th^2;
     * Taylor series near zero keep full precision for tiny angles. */
    double a, b;
    if (th < 1e-4) {
        a = 1.0 - th2 / 6.0;
        b = 0.5 - th2 / 24.0;
    } else {
        a = sin(th) / th;
        b = (1.0 - cos(th)) / th2;
    }
    double x = rvec[0], y = rvec[1], z = rvec[2];
    R[0] = 1.0 - b * (y * y + z * z);
    R[1] = -a * z + b * x * y;
    R[2] = a * y + b * x * z;
    R[3] = a * z + b * x * y;
    R[4] = 1.0 - b * (x * x + z * z);
    R[5] = -a * x + b * y * z;
    R[6] = -a * y + b * x * z;
    R[7] = a * x + b * y * z;
    R[8] = 1.0 - b * (x * x + y * y);
}

void dc_emu_pose_from_rvec(const double rvec[3], const double tvec[3], dc_emu_pose *pose)
{
    dc_emu_rodrigues(rvec, pose->R);
    for (int i = 0; i < 3; i++)
        pose->t[i] = tvec[i];
}

void dc_emu_camera_distort(const dc_emu_camera *cam, double x, double y, double *xd, double *yd, double jac[4])
{
    const double *k = cam->dist;
    double r2 = x * x + y * y;
    double num = 1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[4]));
    double den = 1.0 + r2 * (k[5] + r2 * (k[6] + r2 * k[7]));
    double rad = num / den;
    double p1 = k[2], p2 = k[3];
    *xd = x * rad + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    *yd = y * rad + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    if (jac != NULL) {
        double dnum = k[0] + r2 * (2.0 * k[1] + 3.0 * r2 * k[4]);
        double dden = k[5] + r2 * (2.0 * k[6] + 3.0 * r2 * k[7]);
        double drad = (dnum * den - num * dden) / (den * den); /* d rad / d r2 */
        jac[0] = rad + 2.0 * x * x * drad + 2.0 * p1 * y + 6.0 * p2 * x;
        jac[1] = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y;
        jac[2] = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y;
        jac[3] = rad + 2.0 * y * y * drad + 6.0 * p1 * y + 2.0 * p2 * x;
    }
}

void dc_emu_camera_to_pixel(const dc_emu_camera *cam, double xd, double yd, double *u, double *v)
{
    *u = cam->fx * xd + cam->skew * yd + cam->cx;
    *v = cam->fy * yd + cam->cy;
}

void dc_emu_camera_from_pixel(const dc_emu_camera *cam, double u, double v, double *xd, double *yd)
{
    *yd = (v - cam->cy) / cam->fy;
    *xd = (u - cam->cx - cam->skew * *yd) / cam->fx;
}

int dc_emu_camera_project(const dc_emu_camera *cam, const double p_cam[3], double *u, double *v)
{
    if (!(p_cam[2] > 0.0))
        return -1;
    double xd, yd;
    dc_emu_camera_distort(cam, p_cam[0] / p_cam[2], p_cam[1] / p_cam[2], &xd, &yd, NULL);
    dc_emu_camera_to_pixel(cam, xd, yd, u, v);
    return 0;
}

int dc_emu_camera_project_board(const dc_emu_camera *cam, const dc_emu_pose *pose, double x_mm, double y_mm, double *u,
                            double *v)
{
    const double *R = pose->R;
    double p[3];
    for (int i = 0; i < 3; i++)
        p[i] = R[3 * i] * x_mm + R[3 * i + 1] * y_mm + pose->t[i];
    return dc_emu_camera_project(cam, p, u, v);
}

int dc_emu_camera_undistort_from(const dc_emu_camera *cam, double u, double v, double x0, double y0, double *x,
                             double *y)
{
    double tx, ty;
    dc_emu_camera_from_pixel(cam, u, v, &tx, &ty);
    double cx = x0, cy = y0, fx, fy, jac[4];
    dc_emu_camera_distort(cam, cx, cy, &fx, &fy, jac);
    fx -= tx;
    fy -= ty;
    double tol = 1e-15 * (1.0 + fabs(tx) + fabs(ty));
    for (int it = 0; it < 100; it++) {
        double res = fabs(fx) + fabs(fy);
        if (res <= tol) {
            *x = cx;
            *y = cy;
            return it;
        }
        double det = jac[0] * jac[3] - jac[1] * jac[2];
        if (!(det > 0.0))
            return -1;
        double dx = -(jac[3] * fx - jac[1] * fy) / det;
        double dy = -(-jac[2] * fx + jac[0] * fy) / det;
        /* Halve the step until the residual drops: keeps Newton inside the
         * region where the distortion is monotonic. */
        double nx = cx, ny = cy, gx = fx, gy = fy, njac[4];
        int accepted = 0;
        for (int h = 0; h < 40; h++) {
            nx = cx + dx;
            ny = cy + dy;
            dc_emu_camera_distort(cam, nx, ny, &gx, &gy, njac);
            gx -= tx;
            gy -= ty;
            if (fabs(gx) + fabs(gy) < res || (dx == 0.0 && dy == 0.0)) {
                accepted = 1;
                break;
            }
            dx *= 0.5;
            dy *= 0.5;
        }
        if (!accepted) {
            /* No decrease at all: we sit at the limit of double precision. */
            if (res <= 64.0 * tol) {
                *x = cx;
                *y = cy;
                return it;
            }
            return -1;
        }
        cx = nx;
        cy = ny;
        fx = gx;
        fy = gy;
        for (int i = 0; i < 4; i++)
            jac[i] = njac[i];
    }
    return -1;
}

int dc_emu_camera_undistort(const dc_emu_camera *cam, double u, double v, double *x, double *y)
{
    double xd, yd;
    dc_emu_camera_from_pixel(cam, u, v, &xd, &yd);
    return dc_emu_camera_undistort_from(cam, u, v, xd, yd, x, y);
}
