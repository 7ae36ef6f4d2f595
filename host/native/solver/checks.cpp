// Degenerate input, each with a message that names the cause.
#include <Eigen/Dense>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>

#include "solver/calibrate.hpp"

namespace dotcal::solver {
namespace {

// Ratio of the small to the large spread of a point set: 0 for a line.
double flatness(const std::vector<Eigen::Vector2d> &pts)
{
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto &p : pts)
        mean += p;
    mean /= double(pts.size());
    Eigen::Matrix2d c = Eigen::Matrix2d::Zero();
    for (const auto &p : pts)
        c += (p - mean) * (p - mean).transpose();
    // Eigenvalues of the symmetric 2x2 scatter in closed form.
    const double half_trace = 0.5 * (c(0, 0) + c(1, 1));
    const double gap = std::hypot(0.5 * (c(0, 0) - c(1, 1)), c(0, 1));
    const double big = half_trace + gap, small = half_trace - gap;
    return big > 0 ? std::sqrt(std::max(small, 0.0) / big) : 0.0;
}

} // namespace

void check_input(const CalibrationInput &in, std::vector<ViewReport> *views)
{
    if (in.width <= 0 || in.height <= 0) {
        std::ostringstream m;
        m << "image size " << in.width << "x" << in.height << " is not positive";
        throw std::invalid_argument(m.str());
    }
    if (!(in.diameter_mm >= 0.0) || !std::isfinite(in.diameter_mm))
        throw std::invalid_argument("dot diameter is negative or not finite");
    views->assign(in.views.size(), ViewReport());
    int usable = 0, collinear = 0;
    std::ostringstream why;
    for (size_t v = 0; v < in.views.size(); v++) {
        const ViewObservations &o = in.views[v];
        const size_t n = o.board.size();
        if (o.row.size() != n || o.col.size() != n || o.pixel.size() != n ||
            (!o.major.empty() && o.major.size() != n) || (!o.minor.empty() && o.minor.size() != n) ||
            (!o.weight.empty() && o.weight.size() != n) || (!o.diameter.empty() && o.diameter.size() != n)) {
            std::ostringstream m;
            m << "view " << v << ": mismatched counts (row " << o.row.size() << ", col " << o.col.size() << ", u/v "
              << o.pixel.size() << ", board " << n << ")";
            throw std::invalid_argument(m.str());
        }
        std::set<std::pair<int, int>> seen;
        for (size_t i = 0; i < n; i++) {
            if (!o.pixel[i].allFinite() || !o.board[i].allFinite() ||
                (!o.major.empty() && !(std::isfinite(o.major[i]) && std::isfinite(o.minor[i])))) {
                std::ostringstream m;
                m << "view " << v << ": dot " << i << " (row " << o.row[i] << ", col " << o.col[i]
                  << ") has a NaN or infinite coordinate";
                throw std::invalid_argument(m.str());
            }
            if (!o.weight.empty() && !(std::isfinite(o.weight[i]) && o.weight[i] > 0.0)) {
                std::ostringstream m;
                m << "view " << v << ": dot " << i << " (row " << o.row[i] << ", col " << o.col[i]
                  << ") has a weight that is not positive and finite";
                throw std::invalid_argument(m.str());
            }
            if (!seen.insert({o.row[i], o.col[i]}).second) {
                std::ostringstream m;
                m << "view " << v << ": dot (row " << o.row[i] << ", col " << o.col[i] << ") appears twice";
                throw std::invalid_argument(m.str());
            }
        }
        ViewReport &r = (*views)[v];
        r.dots = int(n);
        if (n < 6) {
            r.reason = "only " + std::to_string(n) + " dots (at least 6 needed)";
        } else if (flatness(o.board) < 1e-3) {
            r.reason = "its dots are collinear on the board";
            collinear++;
        } else if (flatness(o.pixel) < 1e-3) {
            r.reason = "its dots are collinear in the image (board seen edge-on)";
            collinear++;
        } else {
            r.used = true;
            usable++;
            continue;
        }
        why << (why.tellp() > 0 ? "; " : "") << "view " << v << ": " << r.reason;
    }
    if (usable >= 3)
        return;
    std::ostringstream m;
    if (collinear > 0 && usable == 0 && collinear == int(in.views.size()))
        m << "all dots are collinear in every view: the board's dots must span two directions (" << why.str()
          << ")";
    else
        m << "fewer than 3 usable views (" << usable << " of " << in.views.size() << " usable"
          << (why.tellp() > 0 ? ": " + why.str() : std::string()) << ")";
    throw std::invalid_argument(m.str());
}

namespace {

void throw_if_parallel(const std::vector<Eigen::Vector3d> &normals, double min_deg)
{
    double widest = 0.0;
    for (size_t i = 0; i < normals.size(); i++)
        for (size_t j = i + 1; j < normals.size(); j++) {
            const double c = std::fabs(normals[i].dot(normals[j]));
            widest = std::max(widest, std::acos(std::min(1.0, c)));
        }
    const double widest_deg = widest * 180.0 / M_PI;
    if (widest_deg < min_deg) {
        std::ostringstream m;
        m.precision(2);
        m << std::fixed << "all views are parallel to each other (board normals within " << widest_deg
          << " deg): tilt the board differently between views";
        throw std::invalid_argument(m.str());
    }
}

} // namespace

void check_not_parallel(const std::vector<Eigen::Matrix3d> &homographies, int width, int height)
{
    // For parallel boards, H_j = H_i S with S a similarity of the plane, so
    // the normal h1 x h2 has the same direction whatever K is used to
    // normalise; any plausible K therefore measures whether the tilts differ.
    const double f = std::max(width, height);
    Eigen::Matrix3d k_inv;
    k_inv << 1.0 / f, 0, -0.5 * (width - 1) / f, 0, 1.0 / f, -0.5 * (height - 1) / f, 0, 0, 1;
    std::vector<Eigen::Vector3d> normals;
    for (const auto &h : homographies) {
        const Eigen::Matrix3d m = k_inv * h;
        normals.push_back(m.col(0).normalized().cross(m.col(1).normalized()).normalized());
    }
    throw_if_parallel(normals, 1.0);
}

double widest_normal_angle_deg(const std::vector<Pose> &poses)
{
    double widest = 0.0;
    for (size_t i = 0; i < poses.size(); i++)
        for (size_t j = i + 1; j < poses.size(); j++) {
            const double c = std::fabs(poses[i].rotation.col(2).dot(poses[j].rotation.col(2)));
            widest = std::max(widest, std::acos(std::min(1.0, c)));
        }
    return widest * 180.0 / M_PI;
}

void check_poses_not_parallel(const std::vector<Pose> &poses)
{
    // Lens distortion bends the homographies enough to hide parallel boards
    // from the test above; the refined poses show them.
    std::vector<Eigen::Vector3d> normals;
    for (const auto &p : poses)
        normals.push_back(p.rotation.col(2));
    throw_if_parallel(normals, 2.0);
}

} // namespace dotcal::solver
