#include "solver/pose.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "solver/circle_bias.hpp"
#include "solver/homography.hpp"
#include "solver/zhang.hpp"

namespace dotcal::solver {
namespace {

using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat66 = Eigen::Matrix<double, 6, 6>;

[[noreturn]] void fail(const std::string &why) { throw std::invalid_argument("board pose: " + why); }

Eigen::Matrix3d cross_matrix(const Eigen::Vector3d &v)
{
    Eigen::Matrix3d m;
    m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return m;
}

Eigen::Matrix3d exp_rotation(const Eigen::Vector3d &w)
{
    const double angle = w.norm();
    return angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

double squared_error(const Intrinsics &k, const Pose &p, const std::vector<Eigen::Vector2d> &board,
                     const std::vector<Eigen::Vector2d> &target)
{
    double sum = 0.0;
    for (size_t i = 0; i < board.size(); i++) {
        const Eigen::Vector3d pc = p.rotation * Eigen::Vector3d(board[i].x(), board[i].y(), 0.0) + p.translation;
        if (!(pc.z() > 0.0))
            return INFINITY;
        sum += (target[i] - project(k, pc)).squaredNorm();
    }
    return std::isfinite(sum) ? sum : INFINITY;
}

// Levenberg-Marquardt on the pixel error; the rotation is updated on the
// left, R <- exp([w]x) R, so d(R X)/dw = -[R X]x. Returns the steps taken.
int refine(const Intrinsics &k, const std::vector<Eigen::Vector2d> &board, const std::vector<Eigen::Vector2d> &target,
           int max_iterations, Pose *pose)
{
    double cost = squared_error(k, *pose, board, target);
    if (!std::isfinite(cost))
        fail("the initial pose puts dots behind the camera");
    double lambda = 1e-6;
    int steps = 0;
    Eigen::Matrix<double, 2, 3> jx;
    Eigen::Matrix<double, 2, 6> j;
    for (int it = 0; it < max_iterations; it++) {
        Mat66 a = Mat66::Zero();
        Vec6 g = Vec6::Zero();
        for (size_t i = 0; i < board.size(); i++) {
            const Eigen::Vector3d rx = pose->rotation * Eigen::Vector3d(board[i].x(), board[i].y(), 0.0);
            const Eigen::Vector2d r = target[i] - project(k, rx + pose->translation, nullptr, &jx);
            j.leftCols<3>() = -jx * cross_matrix(rx);
            j.rightCols<3>() = jx;
            a.noalias() += j.transpose() * j;
            g.noalias() += j.transpose() * r;
        }
        bool accepted = false;
        for (int tries = 0; tries < 12 && !accepted; tries++) {
            Mat66 damped = a;
            damped.diagonal() *= 1.0 + lambda;
            const Vec6 step = damped.ldlt().solve(g);
            if (!step.allFinite()) {
                lambda *= 10.0;
                continue;
            }
            Pose next;
            next.rotation = exp_rotation(step.head<3>()) * pose->rotation;
            next.translation = pose->translation + step.tail<3>();
            const double next_cost = squared_error(k, next, board, target);
            if (next_cost <= cost) {
                const bool tiny_step = step.head<3>().norm() < 1e-15 &&
                                       step.tail<3>().norm() < 1e-15 * (1.0 + pose->translation.norm());
                const bool settled = cost - next_cost <= 1e-14 * cost + 1e-30 || tiny_step;
                *pose = next;
                cost = next_cost;
                lambda = std::max(lambda * 0.1, 1e-12);
                accepted = true;
                steps++;
                if (settled)
                    return steps;
            } else {
                lambda *= 10.0;
            }
        }
        if (!accepted)
            break; // no step lowers the error: the minimum, to double precision
    }
    return steps;
}

} // namespace

bool back_project(const Intrinsics &k, const Pose &p, const Eigen::Vector2d &uv, Eigen::Vector2d *board)
{
    Eigen::Vector2d xy;
    if (!unproject(k, uv, &xy))
        return false;
    const Eigen::Vector3d ray(xy.x(), xy.y(), 1.0);
    const Eigen::Vector3d n = p.rotation.col(2);
    const double denom = n.dot(ray);
    if (std::fabs(denom) < 1e-12)
        return false;
    const Eigen::Vector3d q = p.rotation.transpose() * (ray * (n.dot(p.translation) / denom) - p.translation);
    *board = q.head<2>();
    return true;
}

double nominal_diameter_mm(const dc_target &t, int row, int col)
{
    return dc_target_dot_diameter_um(&t, row, col) / 1000.0;
}

std::vector<double> dot_radii(const ViewObservations &o, double radius_mm, bool has_marker)
{
    std::vector<double> r(o.board.size(), radius_mm);
    if (o.diameter.size() == o.board.size())
        for (size_t i = 0; i < r.size(); i++)
            if (o.diameter[i] > 0)
                r[i] = 0.5 * o.diameter[i];
    if (!has_marker || o.major.size() != o.board.size() || o.minor.size() != o.board.size())
        return r;
    std::vector<double> sizes;
    double marker = 0.0;
    for (size_t i = 0; i < o.board.size(); i++) {
        const double s = std::sqrt(std::max(o.major[i] * o.minor[i], 0.0));
        if (o.row[i] == 0 && o.col[i] == 0)
            marker = s;
        else
            sizes.push_back(s);
    }
    if (!(marker > 0) || sizes.empty())
        return r;
    std::nth_element(sizes.begin(), sizes.begin() + long(sizes.size() / 2), sizes.end());
    const double typical = sizes[sizes.size() / 2];
    if (typical > 0)
        for (size_t i = 0; i < o.board.size(); i++)
            if (o.row[i] == 0 && o.col[i] == 0)
                r[i] *= marker / typical;
    return r;
}

PoseResult solve_board_pose(const Intrinsics &k, const std::vector<Eigen::Vector2d> &board,
                            const std::vector<Eigen::Vector2d> &pixels, const std::vector<double> &radius_mm,
                            const PoseOptions &opt)
{
    const size_t n = board.size();
    if (pixels.size() != n || (opt.bias_correction && radius_mm.size() != n))
        fail("mismatched counts of board points, pixels and radii");
    if (n < 4)
        fail("needs at least 4 dots, got " + std::to_string(n));
    for (size_t i = 0; i < n; i++)
        if (!board[i].allFinite() || !pixels[i].allFinite())
            fail("dot " + std::to_string(i) + " is NaN or infinite");

    // The board's own layout must span the plane: dots on one line leave the
    // rotation about that line free.
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto &b : board)
        mean += b;
    mean /= double(n);
    Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
    for (const auto &b : board)
        scatter += (b - mean) * (b - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
    if (!(eig.eigenvalues()[1] > 0))
        fail("all dots are at one point of the board");
    if (!(eig.eigenvalues()[0] > 1e-10 * eig.eigenvalues()[1]))
        fail("the dots are collinear (one line of the board), which leaves the pose undetermined");

    std::vector<Eigen::Vector2d> rays(n);
    for (size_t i = 0; i < n; i++)
        if (!unproject(k, pixels[i], &rays[i])) {
            std::ostringstream m;
            m << "dot " << i << " at (" << pixels[i].x() << ", " << pixels[i].y()
              << ") px is outside the camera model's valid field (its distortion cannot be undone there)";
            fail(m.str());
        }
    // The DLT in normalised coordinates: the homography is then K^-1 H, the pose's [r1 r2 t] up to scale.
    Eigen::Matrix3d h;
    if (!fit_homography(board, rays, &h))
        fail("no homography fits the dots (fewer than 4 in general position, or the board seen edge-on)");
    Intrinsics unit = Intrinsics::Zero();
    unit[FX] = unit[FY] = 1.0;
    PoseResult out;
    out.pose = pose_from_homography(unit, h);
    if (!out.pose.rotation.allFinite() || !out.pose.translation.allFinite())
        fail("the homography gives no pose");

    out.offsets.assign(n, Eigen::Vector2d::Zero());
    out.iterations = refine(k, board, pixels, opt.max_iterations, &out.pose);
    if (opt.bias_correction) {
        const RimSamples rim(opt.boundary_samples);
        std::vector<Eigen::Vector2d> target(n);
        for (int round = 0; round < opt.max_bias_rounds; round++) {
            double change = 0.0;
            for (size_t i = 0; i < n; i++) {
                Eigen::Vector2d o;
                if (!contour_centre_offset(k, out.pose, board[i], radius_mm[i], rim, &o))
                    o.setZero();
                change = std::max(change, (o - out.offsets[i]).norm());
                out.offsets[i] = o;
                target[i] = pixels[i] - o;
            }
            out.iterations += refine(k, board, target, opt.max_iterations, &out.pose);
            out.bias_rounds++;
            if (change < opt.offset_tolerance_px)
                break;
        }
    }

    double sum = 0.0;
    out.residuals.resize(n);
    out.board_mm.resize(n);
    for (size_t i = 0; i < n; i++) {
        const Eigen::Vector3d pc =
            out.pose.rotation * Eigen::Vector3d(board[i].x(), board[i].y(), 0.0) + out.pose.translation;
        if (!(pc.z() > 0.0))
            fail("the refined pose puts dot " + std::to_string(i) + " behind the camera");
        out.residuals[i] = pixels[i] - out.offsets[i] - project(k, pc);
        sum += out.residuals[i].squaredNorm();
        if (!back_project(k, out.pose, pixels[i] - out.offsets[i], &out.board_mm[i]))
            out.board_mm[i].setConstant(NAN);
    }
    out.rms_px = std::sqrt(sum / double(n));
    return out;
}

} // namespace dotcal::solver
