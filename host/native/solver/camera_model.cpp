#include "solver/camera_model.hpp"

#include <Eigen/LU>
#include <cmath>

namespace dotcal::solver {

Eigen::Vector2d distort(const Intrinsics &k, const Eigen::Vector2d &xy, Eigen::Matrix2d *d_xy,
                        Eigen::Matrix<double, 2, 8> *d_dist)
{
    const double x = xy.x(), y = xy.y();
    const double r2 = x * x + y * y, r4 = r2 * r2, r6 = r4 * r2;
    const double num = 1.0 + k[K1] * r2 + k[K2] * r4 + k[K3] * r6;
    const double den = 1.0 + k[K4] * r2 + k[K5] * r4 + k[K6] * r6;
    const double inv_den = 1.0 / den;
    const double radial = num * inv_den;
    const double p1 = k[P1], p2 = k[P2];
    Eigen::Vector2d d(x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                      y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y);
    if (d_xy) {
        const double dnum = k[K1] + 2.0 * k[K2] * r2 + 3.0 * k[K3] * r4;
        const double dden = k[K4] + 2.0 * k[K5] * r2 + 3.0 * k[K6] * r4;
        const double dradial = (dnum - radial * dden) * inv_den; // d radial / d r2
        (*d_xy)(0, 0) = radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x;
        (*d_xy)(0, 1) = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y;
        (*d_xy)(1, 0) = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y;
        (*d_xy)(1, 1) = radial + 2.0 * y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x;
    }
    if (d_dist) {
        // Columns: k1 k2 p1 p2 k3 k4 k5 k6 (the Intrinsic order from K1).
        const double a = inv_den, b = -radial * inv_den;
        d_dist->col(0) << x * r2 * a, y * r2 * a;
        d_dist->col(1) << x * r4 * a, y * r4 * a;
        d_dist->col(2) << 2.0 * x * y, r2 + 2.0 * y * y;
        d_dist->col(3) << r2 + 2.0 * x * x, 2.0 * x * y;
        d_dist->col(4) << x * r6 * a, y * r6 * a;
        d_dist->col(5) << x * r2 * b, y * r2 * b;
        d_dist->col(6) << x * r4 * b, y * r4 * b;
        d_dist->col(7) << x * r6 * b, y * r6 * b;
    }
    return d;
}

bool undistort(const Intrinsics &k, const Eigen::Vector2d &distorted, Eigen::Vector2d *xy)
{
    Eigen::Vector2d p = distorted;
    for (int it = 0; it < 50; it++) {
        Eigen::Matrix2d j;
        const Eigen::Vector2d err = distort(k, p, &j) - distorted;
        if (!err.allFinite())
            return false;
        const double det = j.determinant();
        if (!(std::fabs(det) > 1e-12))
            return false;
        const Eigen::Vector2d step = j.inverse() * err;
        p -= step;
        // Newton converges quadratically: a step this small leaves ~1e-24 behind.
        if (step.squaredNorm() < 1e-24 * (1.0 + p.squaredNorm()))
            break;
    }
    const double residual = (distort(k, p) - distorted).norm();
    *xy = p;
    return residual < 1e-9;
}

Eigen::Vector2d project(const Intrinsics &k, const Eigen::Vector3d &p_cam, JacIntrinsics *d_intr,
                        Eigen::Matrix<double, 2, 3> *d_point)
{
    const double inv_z = 1.0 / p_cam.z();
    const Eigen::Vector2d xy(p_cam.x() * inv_z, p_cam.y() * inv_z);
    Eigen::Matrix2d dd_xy;
    Eigen::Matrix<double, 2, 8> dd_dist;
    const bool want = d_intr || d_point;
    const Eigen::Vector2d d = distort(k, xy, want ? &dd_xy : nullptr, d_intr ? &dd_dist : nullptr);
    const double fx = k[FX], fy = k[FY], s = k[SKEW];
    const Eigen::Vector2d uv(fx * d.x() + s * d.y() + k[CX], fy * d.y() + k[CY]);
    // d(uv)/d(distorted) = [[fx, s], [0, fy]]
    if (d_intr) {
        d_intr->setZero();
        (*d_intr)(0, FX) = d.x();
        (*d_intr)(0, SKEW) = d.y();
        (*d_intr)(0, CX) = 1.0;
        (*d_intr)(1, FY) = d.y();
        (*d_intr)(1, CY) = 1.0;
        const Eigen::Matrix<double, 2, 8> j = (Eigen::Matrix2d() << fx, s, 0.0, fy).finished() * dd_dist;
        d_intr->block<2, 8>(0, K1) = j;
    }
    if (d_point) {
        const Eigen::Matrix2d duv_xy = (Eigen::Matrix2d() << fx, s, 0.0, fy).finished() * dd_xy;
        Eigen::Matrix<double, 2, 3> dxy_p;
        dxy_p << inv_z, 0.0, -xy.x() * inv_z, 0.0, inv_z, -xy.y() * inv_z;
        *d_point = duv_xy * dxy_p;
    }
    return uv;
}

bool unproject(const Intrinsics &k, const Eigen::Vector2d &uv, Eigen::Vector2d *xy)
{
    const double yd = (uv.y() - k[CY]) / k[FY];
    const double xd = (uv.x() - k[CX] - k[SKEW] * yd) / k[FX];
    return undistort(k, Eigen::Vector2d(xd, yd), xy);
}

} // namespace dotcal::solver
