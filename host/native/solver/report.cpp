// Per-view and per-dot figures, and the seed paper's: back-projection error
// on the board in mm, dot radius in px and mm, distortion in %.
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "solver/calibrate.hpp"
#include "solver/lm.hpp"
#include "solver/pose.hpp"

namespace dotcal::solver {
namespace {

// Largest radial displacement by the distortion, in % of the undistorted
// radius, over a grid of pixels covering the image.
double max_radial_distortion_pct(const Intrinsics &k, int width, int height)
{
    double worst = 0.0;
    const int steps = 24; // the largest displacement is at the border, which the grid includes
    for (int j = 0; j <= steps; j++)
        for (int i = 0; i <= steps; i++) {
            const Eigen::Vector2d uv((width - 1) * double(i) / steps, (height - 1) * double(j) / steps);
            const double yd = (uv.y() - k[CY]) / k[FY];
            const Eigen::Vector2d d((uv.x() - k[CX] - k[SKEW] * yd) / k[FX], yd);
            Eigen::Vector2d xy;
            if (d.norm() < 1e-3 || !unproject(k, uv, &xy))
                continue;
            worst = std::max(worst, std::fabs(d.norm() - xy.norm()) / xy.norm());
        }
    return 100.0 * worst;
}

void mean_std(const std::vector<double> &x, double *mean, double *sd)
{
    if (x.empty())
        return;
    double s = 0.0;
    for (double v : x)
        s += v;
    *mean = s / double(x.size());
    double q = 0.0;
    for (double v : x)
        q += (v - *mean) * (v - *mean);
    *sd = x.size() > 1 ? std::sqrt(q / double(x.size() - 1)) : NAN;
}

} // namespace

void fill_report(const CalibrationInput &in, const std::vector<int> &used, const std::vector<Pose> &poses,
                 const std::vector<std::vector<Eigen::Vector2d>> &offsets, const SolveOptions &opt, Calibration *c)
{
    const Intrinsics &k = c->k;
    double sum2 = 0.0, sum2_raw = 0.0, phys_sum = 0.0, phys_sum2 = 0.0;
    size_t count = 0;
    std::vector<double> r_px, r_mm, norms;
    for (size_t u = 0; u < used.size(); u++) {
        const ViewObservations &o = in.views[size_t(used[u])];
        const Pose &p = poses[u];
        ViewReport &vr = c->views[size_t(used[u])];
        const Eigen::AngleAxisd aa(p.rotation);
        vr.rvec = aa.axis() * aa.angle();
        vr.tvec = p.translation;
        double v2 = 0.0, v2_raw = 0.0;
        for (size_t i = 0; i < o.board.size(); i++) {
            DotReport d;
            d.view = used[u];
            d.row = o.row[i];
            d.col = o.col[i];
            d.pixel = o.pixel[i];
            d.offset = offsets[u][i];
            d.corrected = d.pixel - d.offset;
            const Eigen::Vector3d pc = p.rotation * Eigen::Vector3d(o.board[i].x(), o.board[i].y(), 0) + p.translation;
            Eigen::Matrix<double, 2, 3> jx;
            const Eigen::Vector2d proj = project(k, pc, nullptr, &jx);
            d.residual_raw = d.pixel - proj;
            d.residual = d.residual_raw - d.offset;
            d.nominal_mm = o.board[i];
            if (!back_project(k, p, d.corrected, &d.board_mm))
                d.board_mm.setConstant(NAN);
            const double e = (d.board_mm - d.nominal_mm).norm();
            if (std::isfinite(e)) {
                phys_sum += e;
                phys_sum2 += e * e;
                c->phys_max_mm = std::max(c->phys_max_mm, e);
            }
            if (!o.major.empty()) {
                // Area-equivalent radius; the board-to-image Jacobian converts the area to mm^2.
                const double det = std::fabs((jx * p.rotation.leftCols<2>()).determinant());
                d.radius_px = 0.5 * std::sqrt(std::max(o.major[i] * o.minor[i], 0.0));
                d.radius_mm = det > 0 ? d.radius_px / std::sqrt(det) : NAN;
                // The spread of the radius is the seed paper's figure for one dot size:
                // a marker and a coded board's big dots are left out of it.
                const bool other_size = (in.has_marker && d.row == 0 && d.col == 0) ||
                                        (o.diameter.size() == o.board.size() && o.diameter[i] > 0 &&
                                         std::fabs(o.diameter[i] - in.diameter_mm) > 1e-9);
                if (!other_size && std::isfinite(d.radius_mm)) {
                    r_px.push_back(d.radius_px);
                    r_mm.push_back(d.radius_mm);
                }
            }
            v2 += d.residual.squaredNorm();
            v2_raw += d.residual_raw.squaredNorm();
            norms.push_back(d.residual.norm());
            c->dots.push_back(d);
        }
        vr.rms_px = std::sqrt(v2 / double(o.board.size()));
        vr.rms_raw_px = std::sqrt(v2_raw / double(o.board.size()));
        sum2 += v2;
        sum2_raw += v2_raw;
        count += o.board.size();
    }
    c->rms_px = std::sqrt(sum2 / double(count));
    c->rms_raw_px = std::sqrt(sum2_raw / double(count));
    c->phys_mean_mm = phys_sum / double(count);
    c->phys_rms_mm = std::sqrt(phys_sum2 / double(count));
    mean_std(r_px, &c->radius_mean_px, &c->radius_std_px);
    mean_std(r_mm, &c->radius_mean_mm, &c->radius_std_mm);
    c->distortion_pct = max_radial_distortion_pct(k, c->width, c->height);

    // Outliers: beyond the robust loss's reach, or far outside the bulk
    // (the median residual length of 2-D Gaussian noise is 1.18 sigma).
    std::vector<double> sorted = norms;
    std::nth_element(sorted.begin(), sorted.begin() + long(sorted.size() / 2), sorted.end());
    const double sigma_robust = sorted[sorted.size() / 2] / 1.1774;
    const double limit = opt.robust != RobustLoss::None ? 2.0 * opt.robust_px : std::max(5.0 * sigma_robust, 0.1);
    for (auto &d : c->dots)
        d.outlier = d.residual.norm() > limit;
}

} // namespace dotcal::solver
