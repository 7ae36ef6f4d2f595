/* The renderer's camera: OpenCV's pinhole model with its distortion, in double.
 *
 * Normalised coordinates (x, y) = (X/Z, Y/Z) of a camera-frame point are
 * distorted exactly as cv::projectPoints does (rational model):
 *   r2 = x^2 + y^2
 *   radial = (1 + k1 r2 + k2 r2^2 + k3 r2^3) / (1 + k4 r2 + k5 r2^2 + k6 r2^3)
 *   xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
 *   yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
 * and mapped to pixels by u = fx xd + skew yd + cx, v = fy yd + cy. Pixel
 * (0, 0) is the centre of the top-left pixel. OpenCV itself ignores skew; it
 * is kept so a full intrinsic matrix can be rendered.
 */
#ifndef DC_EMU_CAMERA_MODEL_H
#define DC_EMU_CAMERA_MODEL_H

#include <stddef.h>
#include <stdint.h>

#define DC_EMU_CAMERA_MAX_SIDE 16384

typedef struct {
    int32_t width;
    int32_t height;
    double fx, fy, cx, cy, skew;
    double dist[8];     /* k1 k2 p1 p2 k3 k4 k5 k6; entries past dist_count are 0 */
    int32_t dist_count; /* 0, 4, 5 or 8 */
} dc_emu_camera;

/* Board-to-camera rigid motion: p_cam = R p_board + t (mm). */
typedef struct {
    double R[9]; /* row-major */
    double t[3];
} dc_emu_pose;

/* Checks sizes, focal lengths and finiteness; returns 0 or -1 with a message. */
int dc_emu_camera_validate(const dc_emu_camera *cam, char *err, size_t err_cap);

/* Rotation matrix of a Rodrigues vector (axis * angle in radians). */
void dc_emu_rodrigues(const double rvec[3], double R[9]);
void dc_emu_pose_from_rvec(const double rvec[3], const double tvec[3], dc_emu_pose *pose);

/* Normalised undistorted -> normalised distorted; jac (may be NULL) receives
 * d(xd, yd)/d(x, y) row-major. */
void dc_emu_camera_distort(const dc_emu_camera *cam, double x, double y, double *xd, double *yd, double jac[4]);

/* Normalised distorted <-> pixels (the affine part of the model). */
void dc_emu_camera_to_pixel(const dc_emu_camera *cam, double xd, double yd, double *u, double *v);
void dc_emu_camera_from_pixel(const dc_emu_camera *cam, double u, double v, double *xd, double *yd);

/* Camera-frame point -> pixel. Returns 0, or -1 when the point is not in
 * front of the camera (Z <= 0). */
int dc_emu_camera_project(const dc_emu_camera *cam, const double p_cam[3], double *u, double *v);

/* Board point (mm, Z = 0 plane) -> pixel through a pose; same return. */
int dc_emu_camera_project_board(const dc_emu_camera *cam, const dc_emu_pose *pose, double x_mm, double y_mm, double *u,
                            double *v);

/* Pixel -> normalised undistorted ray (x, y, 1) by damped Newton iteration on
 * the distortion, started at (x0, y0) (pass the distorted point when there is
 * no better guess). Returns the number of iterations, or -1 when it does not
 * converge to 1e-14 (distortion not invertible there). */
int dc_emu_camera_undistort_from(const dc_emu_camera *cam, double u, double v, double x0, double y0, double *x,
                             double *y);
int dc_emu_camera_undistort(const dc_emu_camera *cam, double u, double v, double *x, double *y);

#endif
