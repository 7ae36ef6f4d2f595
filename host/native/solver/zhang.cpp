#include "solver/zhang.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace dotcal::solver {
namespace {

// Row of Zhang's constraint h_i^T B h_j in b = (B11, B12, B22, B13, B23, B33).
Eigen::Matrix<double, 6, 1> constraint_row(const Eigen::Matrix3d &h, int i, int j)
{
    const Eigen::Vector3d a = h.col(i), c = h.col(j);
    Eigen::Matrix<double, 6, 1> v;
    v << a[0] * c[0], a[0] * c[1] + a[1] * c[0], a[1] * c[1], a[2] * c[0] + a[0] * c[2], a[2] * c[1] + a[1] * c[2],
        a[2] * c[2];
    return v;
}

// Solves for b with some entries forced to zero (free[i] == false) and,
// for a fixed aspect ratio, B22 tied to B11. Returns false if B is not a
// valid absolute-conic image.
bool solve_b(const Eigen::MatrixXd &v, bool skew_free, bool principal_free, bool aspect_tied, Eigen::Matrix3d *k_out)
{
    // Column map from b to the unknowns.
    std::vector<Eigen::Matrix<double, 6, 1>> basis;
    auto unit = [](int i) {
        Eigen::Matrix<double, 6, 1> e = Eigen::Matrix<double, 6, 1>::Zero();
        e[i] = 1.0;
        return e;
    };
    if (aspect_tied)
        basis.push_back(unit(0) + unit(2));
    else {
        basis.push_back(unit(0));
        basis.push_back(unit(2));
    }
    if (skew_free)
        basis.push_back(unit(1));
    if (principal_free) {
        basis.push_back(unit(3));
        basis.push_back(unit(4));
    }
    basis.push_back(unit(5));
    Eigen::MatrixXd m(6, basis.size());
    for (size_t i = 0; i < basis.size(); i++)
        m.col(Eigen::Index(i)) = basis[i];
    const Eigen::MatrixXd a = v * m;
    if (a.rows() < a.cols() - 1)
        return false;
    // The square a^T a needs no QR preconditioning; its singular values are
    // the squares of a's.
    const Eigen::MatrixXd ata = a.transpose() * a;
    Eigen::JacobiSVD<Eigen::MatrixXd, Eigen::NoQRPreconditioner> svd(ata, Eigen::ComputeFullV);
    const Eigen::VectorXd sv = svd.singularValues();
    if (sv.size() >= 2 && !(sv[sv.size() - 2] > 1e-16 * sv[0]))
        return false; // a second null direction: the views leave the camera undetermined
    Eigen::Matrix<double, 6, 1> b = m * svd.matrixV().col(a.cols() - 1);
    if (b[0] < 0)
        b = -b;
    const double b11 = b[0], b12 = b[1], b22 = b[2], b13 = b[3], b23 = b[4], b33 = b[5];
    const double d = b11 * b22 - b12 * b12;
    if (!(b11 > 0) || !(d > 0))
        return false;
    const double v0 = (b12 * b13 - b11 * b23) / d;
    const double lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    if (!(lambda / b11 > 0))
        return false;
    const double alpha = std::sqrt(lambda / b11);
    const double beta = std::sqrt(lambda * b11 / d);
    const double gamma = -b12 * alpha * alpha * beta / lambda;
    const double u0 = gamma * v0 / beta - b13 * alpha * alpha / lambda;
    *k_out << alpha, gamma, u0, 0, beta, v0, 0, 0, 1;
    // In these coordinates the image spans about [-0.5, 0.5]: a principal
    // point far outside, very unequal focal lengths or a large skew mean the
    // views did not determine the camera, so the caller falls back.
    const bool plausible = std::fabs(u0) < 1.0 && std::fabs(v0) < 1.0 && alpha < 2.0 * beta &&
                           beta < 2.0 * alpha && std::fabs(gamma) < 0.1 * alpha;
    return plausible && k_out->allFinite();
}

} // namespace

bool zhang_intrinsics(const std::vector<Eigen::Matrix3d> &homographies, int width, int height,
                      const FixOptions &fix, Intrinsics *k, std::string *err)
{
    // Work in coordinates where the image spans about [-0.5, 0.5] so the
    // constraint matrix is well conditioned.
    const double s = std::max(width, height);
    const double cx0 = 0.5 * (width - 1), cy0 = 0.5 * (height - 1);
    Eigen::Matrix3d n;
    n << 1.0 / s, 0, -cx0 / s, 0, 1.0 / s, -cy0 / s, 0, 0, 1;
    Eigen::MatrixXd v(2 * homographies.size(), 6);
    for (size_t i = 0; i < homographies.size(); i++) {
        Eigen::Matrix3d h = n * homographies[i];
        h /= h.norm();
        v.row(Eigen::Index(2 * i)) = constraint_row(h, 0, 1).transpose();
        v.row(Eigen::Index(2 * i + 1)) = (constraint_row(h, 0, 0) - constraint_row(h, 1, 1)).transpose();
    }
    Eigen::Matrix3d kn;
    bool ok = solve_b(v, !fix.skew, !fix.principal, fix.aspect, &kn);
    if (!ok) // as OpenCV does: principal point at the centre, focal lengths only
        ok = solve_b(v, false, false, fix.aspect, &kn);
    if (!ok) // one focal length: the least the views must determine
        ok = solve_b(v, false, false, true, &kn);
    if (!ok) {
        *err = "Zhang's closed form found no camera that fits the views (the board must be seen at "
               "different tilts)";
        return false;
    }
    const Eigen::Matrix3d kp = n.inverse() * kn;
    (*k)[FX] = kp(0, 0);
    (*k)[FY] = kp(1, 1);
    (*k)[SKEW] = fix.skew ? 0.0 : kp(0, 1);
    (*k)[CX] = fix.principal ? cx0 : kp(0, 2);
    (*k)[CY] = fix.principal ? cy0 : kp(1, 2);
    if (fix.aspect)
        (*k)[FY] = (*k)[FX];
    return true;
}

Pose pose_from_homography(const Intrinsics &k, const Eigen::Matrix3d &h)
{
    Eigen::Matrix3d kk;
    kk << k[FX], k[SKEW], k[CX], 0, k[FY], k[CY], 0, 0, 1;
    Eigen::Matrix3d m = kk.inverse() * h;
    const double scale = 2.0 / (m.col(0).norm() + m.col(1).norm());
    m *= scale;
    if (m(2, 2) < 0) // the board is in front of the camera
        m = -m;
    Eigen::Matrix3d r;
    r.col(0) = m.col(0);
    r.col(1) = m.col(1);
    r.col(2) = m.col(0).cross(m.col(1));
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d rot = svd.matrixU() * svd.matrixV().transpose();
    if (rot.determinant() < 0) {
        Eigen::Matrix3d u = svd.matrixU();
        u.col(2) = -u.col(2);
        rot = u * svd.matrixV().transpose();
    }
    Pose p;
    p.rotation = rot;
    p.translation = m.col(2);
    return p;
}

void estimate_radial_distortion(const std::vector<ViewObservations> &views, const std::vector<Pose> &poses,
                                Intrinsics *k)
{
    Eigen::Matrix2d ata = Eigen::Matrix2d::Zero();
    Eigen::Vector2d atb = Eigen::Vector2d::Zero();
    Intrinsics pinhole = *k;
    pinhole.segment<8>(K1).setZero();
    const Eigen::Matrix2d f = (Eigen::Matrix2d() << (*k)[FX], (*k)[SKEW], 0.0, (*k)[FY]).finished();
    for (size_t v = 0; v < views.size(); v++) {
        for (size_t i = 0; i < views[v].board.size(); i++) {
            const Eigen::Vector3d pc =
                poses[v].rotation * Eigen::Vector3d(views[v].board[i].x(), views[v].board[i].y(), 0.0) +
                poses[v].translation;
            if (pc.z() <= 0)
                continue;
            const Eigen::Vector2d xy = pc.head<2>() / pc.z();
            const double r2 = xy.squaredNorm();
            const Eigen::Vector2d ideal = project(pinhole, pc);
            const Eigen::Vector2d base = f * xy;
            Eigen::Matrix2d a;
            a.col(0) = base * r2;
            a.col(1) = base * r2 * r2;
            ata += a.transpose() * a;
            atb += a.transpose() * (views[v].pixel[i] - ideal);
        }
    }
    if (std::fabs(ata.determinant()) > 1e-30 * (ata.norm() * ata.norm())) {
        const Eigen::Vector2d kk = ata.ldlt().solve(atb);
        if (kk.allFinite()) {
            (*k)[K1] = kk[0];
            (*k)[K2] = kk[1];
        }
    }
}

} // namespace dotcal::solver
