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

bool denominator_positive(const Intrinsics &k, double r2_max)
{
    const double a = k[K4], b = k[K5], c = k[K6];
    const auto den = [&](double t) { return 1.0 + t * (a + t * (b + t * c)); };
    if (!(den(r2_max) > 0.0))
        return false;
    // The cubic's least value on the interval is at an end or where its
    // derivative a + 2 b t + 3 c t^2 vanishes (den(0) = 1).
    double roots[2];
    int n = 0;
    if (c != 0.0) {
        const double disc = b * b - 3.0 * a * c;
        if (disc >= 0.0) {
            const double s = std::sqrt(disc);
            roots[n++] = (-b + s) / (3.0 * c);
            roots[n++] = (-b - s) / (3.0 * c);
        }
    } else if (b != 0.0) {
        roots[n++] = -a / (2.0 * b);
    }
    for (int i = 0; i < n; i++)
        if (roots[i] > 0.0 && roots[i] < r2_max && !(den(roots[i]) > 0.0))
            return false;
    return true;
}

namespace {

// The unfolded side is the region around the centre where the distortion
// keeps the orientation. The orientation at the point alone does not tell:
// far beyond the fold of a barrel lens the radial and the tangential scale are
// both negative, and the image there is turned by half a turn, not mirrored.
// So the segment from the centre is sampled too. For k1 alone the determinant
// is negative from the fold r* out to sqrt(3) r*, and a pixel at a distorted
// radius up to 3 r* (past any image corner) has its folded solution within
// 2.7 r*: the band then spans over a quarter of the segment, more than the
// 1/8 between samples.
bool unfolded(const Intrinsics &k, const Eigen::Vector2d &xy, const Eigen::Matrix2d &j_at_xy)
{
    if (!(j_at_xy.determinant() > 0.0))
        return false;
    Eigen::Matrix2d j;
    for (int s = 7; s >= 1; s--) {
        distort(k, xy * (s / 8.0), &j);
        if (!(j.determinant() > 0.0))
            return false;
    }
    return true;
}

} // namespace

Inversion undistort_checked(const Intrinsics &k, const Eigen::Vector2d &distorted, Eigen::Vector2d *xy)
{
    Inversion out;
    Eigen::Vector2d p = distorted;
    Eigen::Matrix2d j;
    Eigen::Vector2d err = distort(k, p, &j) - distorted;
    if (!err.allFinite()) {
        *xy = Eigen::Vector2d::Constant(NAN);
        return out;
    }
    // Round-off leaves about 1e-16 of the coordinates: nothing below 1e-15 is worth a step.
    const double floor2 = 1e-30 * (1.0 + distorted.squaredNorm());
    for (int it = 0; it < 100 && err.squaredNorm() > floor2; it++) {
        const double det = j.determinant();
        if (!(std::fabs(det) > 1e-300))
            break;
        Eigen::Vector2d step = j.inverse() * err;
        // Backtracking keeps the iteration from jumping across the fold of a
        // strong lens. Close to the solution a step that fails to lower the
        // error meets round-off, and halving it does not help.
        const int halvings = err.squaredNorm() < 1e6 * floor2 ? 2 : 40;
        bool lowered = false;
        Eigen::Matrix2d j_next;
        Eigen::Vector2d next, err_next;
        for (int h = 0; h < halvings; h++) {
            next = p - step;
            err_next = distort(k, next, &j_next) - distorted;
            if (err_next.allFinite() && err_next.squaredNorm() < err.squaredNorm()) {
                lowered = true;
                break;
            }
            step *= 0.5;
        }
        if (!lowered)
            break;
        p = next;
        err = err_next;
        j = j_next;
    }
    *xy = p;
    // 1e-12 of the normalised image is a few nanopixels at any focal length in use.
    out.converged = err.norm() <= 1e-12 * (1.0 + distorted.norm());
    out.unfolded = out.converged && unfolded(k, p, j);
    return out;
}

bool undistort(const Intrinsics &k, const Eigen::Vector2d &distorted, Eigen::Vector2d *xy)
{
    return undistort_checked(k, distorted, xy).valid();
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

Eigen::Vector2d pixel_to_distorted(const Intrinsics &k, const Eigen::Vector2d &uv)
{
    const double yd = (uv.y() - k[CY]) / k[FY];
    return Eigen::Vector2d((uv.x() - k[CX] - k[SKEW] * yd) / k[FX], yd);
}

Inversion unproject_checked(const Intrinsics &k, const Eigen::Vector2d &uv, Eigen::Vector2d *xy)
{
    return undistort_checked(k, pixel_to_distorted(k, uv), xy);
}

bool unproject(const Intrinsics &k, const Eigen::Vector2d &uv, Eigen::Vector2d *xy)
{
    return unproject_checked(k, uv, xy).valid();
}

} // namespace dotcal::solver
