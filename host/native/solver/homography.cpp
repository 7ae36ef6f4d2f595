#include "solver/homography.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <cmath>

namespace dotcal::solver {
namespace {

// Hartley normalisation: centroid to the origin, mean distance sqrt(2).
Eigen::Matrix3d normaliser(const std::vector<Eigen::Vector2d> &pts)
{
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto &p : pts)
        mean += p;
    mean /= double(pts.size());
    double dist = 0.0;
    for (const auto &p : pts)
        dist += (p - mean).norm();
    dist /= double(pts.size());
    const double s = dist > 0.0 ? std::sqrt(2.0) / dist : 1.0;
    Eigen::Matrix3d t;
    t << s, 0, -s * mean.x(), 0, s, -s * mean.y(), 0, 0, 1;
    return t;
}

Eigen::Vector2d apply(const Eigen::Matrix3d &h, const Eigen::Vector2d &p)
{
    const Eigen::Vector3d q = h * p.homogeneous();
    return q.hnormalized();
}

void refine(const std::vector<Eigen::Vector2d> &board, const std::vector<Eigen::Vector2d> &image, Eigen::Matrix3d *h)
{
    Eigen::Matrix3d cur = *h / (*h)(2, 2);
    double cost = 0.0;
    for (size_t i = 0; i < board.size(); i++)
        cost += (apply(cur, board[i]) - image[i]).squaredNorm();
    double lambda = 1e-6;
    // The normalised DLT starts close: a few steps reach the minimum.
    for (int it = 0; it < 6; it++) {
        Eigen::Matrix<double, 8, 8> a = Eigen::Matrix<double, 8, 8>::Zero();
        Eigen::Matrix<double, 8, 1> g = Eigen::Matrix<double, 8, 1>::Zero();
        for (size_t i = 0; i < board.size(); i++) {
            const double x = board[i].x(), y = board[i].y();
            const double w = cur(2, 0) * x + cur(2, 1) * y + 1.0;
            const double u = (cur(0, 0) * x + cur(0, 1) * y + cur(0, 2)) / w;
            const double v = (cur(1, 0) * x + cur(1, 1) * y + cur(1, 2)) / w;
            Eigen::Matrix<double, 2, 8> j;
            j << x / w, y / w, 1 / w, 0, 0, 0, -u * x / w, -u * y / w, 0, 0, 0, x / w, y / w, 1 / w, -v * x / w,
                -v * y / w;
            const Eigen::Vector2d r = image[i] - Eigen::Vector2d(u, v);
            a.noalias() += j.transpose() * j;
            g.noalias() += j.transpose() * r;
        }
        Eigen::Matrix<double, 8, 8> damped = a;
        damped.diagonal() *= 1.0 + lambda;
        const Eigen::Matrix<double, 8, 1> step = damped.ldlt().solve(g);
        Eigen::Matrix3d next = cur;
        next(0, 0) += step[0], next(0, 1) += step[1], next(0, 2) += step[2];
        next(1, 0) += step[3], next(1, 1) += step[4], next(1, 2) += step[5];
        next(2, 0) += step[6], next(2, 1) += step[7];
        double next_cost = 0.0;
        for (size_t i = 0; i < board.size(); i++)
            next_cost += (apply(next, board[i]) - image[i]).squaredNorm();
        if (std::isfinite(next_cost) && next_cost <= cost) {
            const bool done = cost - next_cost <= 1e-8 * (cost + 1e-30);
            cur = next, cost = next_cost, lambda *= 0.1;
            if (done)
                break;
        } else {
            lambda *= 10.0;
        }
    }
    *h = cur;
}

} // namespace

bool fit_homography(const std::vector<Eigen::Vector2d> &board, const std::vector<Eigen::Vector2d> &image,
                    Eigen::Matrix3d *h)
{
    const size_t n = board.size();
    if (n < 4 || image.size() != n)
        return false;
    const Eigen::Matrix3d tb = normaliser(board), ti = normaliser(image);
    // Accumulate A^T A (9x9) rather than A, so large boards cost no allocation.
    Eigen::Matrix<double, 9, 9> ata = Eigen::Matrix<double, 9, 9>::Zero();
    for (size_t i = 0; i < n; i++) {
        const Eigen::Vector2d b = apply(tb, board[i]), m = apply(ti, image[i]);
        Eigen::Matrix<double, 9, 1> r1, r2;
        r1 << b.x(), b.y(), 1, 0, 0, 0, -m.x() * b.x(), -m.x() * b.y(), -m.x();
        r2 << 0, 0, 0, b.x(), b.y(), 1, -m.y() * b.x(), -m.y() * b.y(), -m.y();
        ata.noalias() += r1 * r1.transpose() + r2 * r2.transpose();
    }
    // SVD of the symmetric A^T A: its singular vectors are its eigenvectors.
    Eigen::JacobiSVD<Eigen::Matrix<double, 9, 9>> svd(ata, Eigen::ComputeFullV);
    const Eigen::Matrix<double, 9, 1> sv = svd.singularValues();
    // A second null direction means the points do not pin down a homography.
    if (!(sv[7] > 1e-12 * sv[0]))
        return false;
    const Eigen::Matrix<double, 9, 1> v = svd.matrixV().col(8);
    Eigen::Matrix3d hn;
    hn << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
    Eigen::Matrix3d full = ti.inverse() * hn * tb;
    if (!full.allFinite() || std::fabs(full(2, 2)) < 1e-300)
        return false;
    refine(board, image, &full);
    *h = full;
    return h->allFinite();
}

} // namespace dotcal::solver
