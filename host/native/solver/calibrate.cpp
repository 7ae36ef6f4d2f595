#include "solver/calibrate.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "solver/circle_bias.hpp"
#include "solver/homography.hpp"
#include "solver/lm.hpp"
#include "solver/param_map.hpp"
#include "solver/pose.hpp"
#include "solver/zhang.hpp"

namespace dotcal::solver {
namespace {

// DOTCAL_SOLVER_PROFILE=1 prints each stage's time to stderr.
struct StageClock {
    bool on = std::getenv("DOTCAL_SOLVER_PROFILE") != nullptr;
    std::chrono::steady_clock::time_point t = std::chrono::steady_clock::now();
    void lap(const char *stage)
    {
        if (!on)
            return;
        const auto now = std::chrono::steady_clock::now();
        std::fprintf(stderr, "solver %-12s %8.3f ms\n", stage, std::chrono::duration<double, std::milli>(now - t).count());
        t = now;
    }
};

// Dot radius of every dot of the used views, mm (pose.hpp's dot_radii).
std::vector<std::vector<double>> view_dot_radii(const CalibrationInput &in, const std::vector<int> &used, double radius)
{
    std::vector<std::vector<double>> out;
    for (int v : used)
        out.push_back(dot_radii(in.views[size_t(v)], radius, in.has_marker));
    return out;
}

// Diameter from the detected ellipses and the current model, when the target omits it.
double estimate_diameter(const CalibrationInput &in, const std::vector<int> &used, const Intrinsics &k,
                         const std::vector<Pose> &poses)
{
    std::vector<double> d;
    for (size_t u = 0; u < used.size(); u++) {
        const ViewObservations &o = in.views[size_t(used[u])];
        if (o.major.empty())
            continue;
        for (size_t i = 0; i < o.board.size(); i++) {
            if (in.has_marker && o.row[i] == 0 && o.col[i] == 0)
                continue;
            const Pose &p = poses[u];
            const Eigen::Vector3d pc = p.rotation * Eigen::Vector3d(o.board[i].x(), o.board[i].y(), 0) + p.translation;
            Eigen::Matrix<double, 2, 3> jx;
            project(k, pc, nullptr, &jx);
            const double det = std::fabs((jx * p.rotation.leftCols<2>()).determinant());
            if (det > 0)
                d.push_back(std::sqrt(o.major[i] * o.minor[i] / det));
        }
    }
    if (d.empty())
        return 0.0;
    std::nth_element(d.begin(), d.begin() + long(d.size() / 2), d.end());
    return d[d.size() / 2];
}

// Weights are relative: scaled to a mean of 1 over the views that are used, so
// sigma_px stays the error of an average dot. Given for some views only, the
// others count as average dots.
void normalise_weights(std::vector<ViewObservations> *views)
{
    double sum = 0.0;
    size_t count = 0;
    for (const auto &v : *views) {
        for (double w : v.weight)
            sum += w;
        count += v.weight.size();
    }
    if (count == 0)
        return;
    const double mean = sum / double(count);
    for (auto &v : *views)
        for (double &w : v.weight)
            w /= mean;
}

size_t count_dots(const std::vector<ViewObservations> &views)
{
    size_t n = 0;
    for (const auto &v : views)
        n += v.board.size();
    return n;
}

// When the closed form fails (near-frontal views through a distorting lens
// bend the homographies too much), try focal lengths over a wide range with
// the principal point at the centre, each refined briefly as pinhole + k1.
bool sweep_focal_length(const std::vector<ViewObservations> &views, const std::vector<Eigen::Matrix3d> &hs,
                        int width, int height, const SolveOptions &opt, Intrinsics *k_best,
                        std::vector<Pose> *poses_best)
{
    FixOptions f;
    f.aspect = f.principal = f.skew = f.tangential = f.k3 = true;
    const ParamMap map(Model::OpenCV5, f);
    SolveOptions quick = opt;
    quick.max_iterations = 6;
    quick.relative_tolerance = 1e-3;
    std::vector<std::vector<Eigen::Vector2d>> zero;
    for (const auto &v : views)
        zero.emplace_back(v.board.size(), Eigen::Vector2d::Zero());
    double best = INFINITY;
    const double side = std::max(width, height);
    for (int i = 0; i <= 16; i++) {
        Intrinsics k = Intrinsics::Zero();
        k[FX] = k[FY] = side * 0.25 * std::pow(2.0, i / 4.0); // 0.25 .. 4 x the image side
        k[CX] = 0.5 * (width - 1);
        k[CY] = 0.5 * (height - 1);
        std::vector<Pose> poses;
        for (const auto &h : hs)
            poses.push_back(pose_from_homography(k, h));
        const BundleStats st = bundle_adjust(views, &zero, map, quick, &k, &poses);
        if (std::isfinite(st.squared_sum) && st.squared_sum < best && k.allFinite() && k[FX] > 0) {
            best = st.squared_sum;
            *k_best = k;
            *poses_best = poses;
        }
    }
    if (opt.fix.skew)
        (*k_best)[SKEW] = 0.0;
    return std::isfinite(best);
}


// How far a view's dots reach across the board in its narrower direction: the
// standard deviation of their board positions along the minor axis of their
// scatter, mm. A whole board reaches its full height; a view of a corner, a
// strip or a few dots much less, and its homography then says little about
// the camera (a patch of a distorting lens is nearly affine and bent).
double narrow_spread_mm(const ViewObservations &o)
{
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto &b : o.board)
        mean += b;
    mean /= double(o.board.size());
    Eigen::Matrix2d c = Eigen::Matrix2d::Zero();
    for (const auto &b : o.board)
        c += (b - mean) * (b - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(c / double(o.board.size()));
    return std::sqrt(std::max(eig.eigenvalues()[0], 0.0));
}

// The views Zhang's closed form starts from: those whose dots span at least
// half the board the widest view spans, in both directions (all of them when
// every view shows the whole board), and at least 3, taken in order of their
// spread. The rest join once the intrinsics exist.
std::vector<size_t> initialisation_views(const std::vector<ViewObservations> &views)
{
    std::vector<double> spread;
    for (const auto &v : views)
        spread.push_back(narrow_spread_mm(v));
    std::vector<size_t> order(views.size());
    for (size_t i = 0; i < order.size(); i++)
        order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return spread[a] > spread[b]; });
    const double widest = spread[order[0]];
    std::vector<size_t> out;
    for (size_t i : order)
        if (out.size() < 3 || spread[i] >= 0.5 * widest)
            out.push_back(i);
    std::sort(out.begin(), out.end());
    return out;
}

template <typename T> std::vector<T> pick(const std::vector<T> &all, const std::vector<size_t> &which)
{
    std::vector<T> out;
    for (size_t i : which)
        out.push_back(all[i]);
    return out;
}

// Zhang's closed form on the homographies (with k1 k2 from the poses), else the
// focal-length sweep; false when both fail, with Zhang's cause in *err.
bool initialise(const std::vector<ViewObservations> &views, const std::vector<Eigen::Matrix3d> &hs, int width,
                int height, const SolveOptions &opt, Intrinsics *k, std::vector<Pose> *poses, std::string *err,
                std::vector<std::string> *notes)
{
    poses->clear();
    if (zhang_intrinsics(hs, width, height, opt.fix, k, err)) {
        for (const auto &h : hs)
            poses->push_back(pose_from_homography(*k, h));
        estimate_radial_distortion(views, *poses, k);
        return true;
    }
    if (!sweep_focal_length(views, hs, width, height, opt, k, poses))
        return false;
    notes->push_back("Zhang's closed form failed (views of similar tilt); started from a focal-length sweep");
    return true;
}

// Refines the start to the centre model (no bias offsets): straight to the
// full model, or, if that fails, eased in through pinhole + k1 k2.
BundleStats first_refinement(const std::vector<ViewObservations> &views, const ParamMap &map, const SolveOptions &opt,
                             Intrinsics *k, std::vector<Pose> *poses, std::vector<std::string> *notes)
{
    std::vector<std::vector<Eigen::Vector2d>> offsets;
    for (const auto &v : views)
        offsets.emplace_back(v.board.size(), Eigen::Vector2d::Zero());
    const Intrinsics k_init = *k;
    const std::vector<Pose> poses_init = *poses;
    SolveOptions coarse = opt;
    coarse.relative_tolerance = 1e-4;
    coarse.initial_lambda = 1e-6; // Zhang's start is close enough for nearly Gauss-Newton steps
    BundleStats st = bundle_adjust(views, &offsets, map, coarse, k, poses);
    if (!st.converged || !k->allFinite() || !((*k)[FX] > 0) || !((*k)[FY] > 0) ||
        std::sqrt(st.squared_sum / std::max<double>(1, double(count_dots(views)))) > 5.0 ||
        widest_normal_angle_deg(*poses) < 2.0) {
        *k = k_init;
        *poses = poses_init;
        const double k1 = (*k)[K1];
        k->segment<8>(K1).setZero();
        (*k)[K1] = k1;
        FixOptions f = opt.fix;
        f.tangential = f.k3 = true;
        SolveOptions pinhole = opt;
        pinhole.relative_tolerance = 1e-6;
        pinhole.max_iterations = 30;
        bundle_adjust(views, &offsets, ParamMap(Model::OpenCV5, f), pinhole, k, poses);
        st = bundle_adjust(views, &offsets, map, coarse, k, poses);
        notes->push_back("needed the pinhole start");
    }
    return st;
}
} // namespace

Calibration calibrate(const CalibrationInput &in, const SolveOptions &opt)
{
    StageClock clock;
    Calibration c;
    c.model = opt.model;
    c.width = in.width;
    c.height = in.height;
    check_input(in, &c.views);

    std::vector<int> used;
    std::vector<ViewObservations> views;
    std::vector<Eigen::Matrix3d> hs;
    for (size_t v = 0; v < in.views.size(); v++) {
        if (!c.views[v].used)
            continue;
        Eigen::Matrix3d h;
        if (!fit_homography(in.views[v].board, in.views[v].pixel, &h)) {
            c.views[v].used = false;
            c.views[v].reason = "no homography fits its dots";
            continue;
        }
        used.push_back(int(v));
        views.push_back(in.views[v]);
        hs.push_back(h);
    }
    if (used.size() < 3) {
        std::ostringstream m;
        m << "fewer than 3 usable views (" << used.size() << " of " << in.views.size()
          << " have dots a homography fits)";
        throw std::invalid_argument(m.str());
    }
    clock.lap("homographies");
    check_not_parallel(hs, in.width, in.height);
    normalise_weights(&views);

    // Zhang's closed form from the views that show much of the board; the
    // others (a coded board's partial views) join from their own poses once
    // the first refinement has the intrinsics.
    const std::vector<size_t> first = initialisation_views(views);
    const std::vector<ViewObservations> first_views = pick(views, first);
    Intrinsics k = Intrinsics::Zero();
    std::string err;
    std::vector<Pose> first_poses;
    if (!initialise(first_views, pick(hs, first), in.width, in.height, opt, &k, &first_poses, &err, &c.notes) &&
        (first.size() == views.size() ||
         !initialise(views, hs, in.width, in.height, opt, &k, &first_poses, &err, &c.notes)))
        throw std::invalid_argument(err);
    const bool from_subset = first_poses.size() == first.size() && first.size() < views.size();
    clock.lap("zhang");

    const ParamMap map(opt.model, opt.fix);
    std::vector<Pose> poses;
    BundleStats st;
    if (!from_subset) {
        poses = first_poses;
        st = first_refinement(views, map, opt, &k, &poses, &c.notes);
    } else {
        st = first_refinement(first_views, map, opt, &k, &first_poses, &c.notes);
        if (!k.allFinite() || !(k[FX] > 0) || !(k[FY] > 0))
            throw std::invalid_argument("the refinement diverged: the views do not determine the camera");
        PoseOptions po;
        po.bias_correction = false;
        std::vector<int> kept_used;
        std::vector<ViewObservations> kept_views;
        size_t next = 0, joined = 0;
        for (size_t v = 0; v < views.size(); v++) {
            Pose p;
            if (next < first.size() && first[next] == v) {
                p = first_poses[next++];
            } else {
                try {
                    p = solve_board_pose(k, views[v].board, views[v].pixel, {}, po).pose;
                    joined++;
                } catch (const std::invalid_argument &e) {
                    c.views[size_t(used[v])].used = false;
                    c.views[size_t(used[v])].reason = std::string("no pose from the first model: ") + e.what();
                    continue;
                }
            }
            poses.push_back(p);
            kept_used.push_back(used[v]);
            kept_views.push_back(views[v]);
        }
        used = kept_used;
        views = kept_views;
        std::ostringstream m;
        m << "Zhang's initialisation used the " << first.size() << " views that show the most of the board; "
          << joined << " more joined the refinement from their own poses";
        c.notes.push_back(m.str());
        const int first_iterations = st.iterations;
        st = first_refinement(views, map, opt, &k, &poses, &c.notes);
        st.iterations += first_iterations;
    }
    if (!k.allFinite() || !(k[FX] > 0) || !(k[FY] > 0))
        throw std::invalid_argument("the refinement diverged: the views do not determine the camera");
    check_poses_not_parallel(poses);
    c.iterations = st.iterations;
    clock.lap("first lm");

    c.diameter_mm = in.diameter_mm > 0 ? in.diameter_mm : estimate_diameter(in, used, k, poses);
    if (in.diameter_mm <= 0 && c.diameter_mm > 0)
        c.notes.push_back("dot diameter estimated from the detected ellipses");
    c.bias_corrected = opt.bias_correction && c.diameter_mm > 0;
    if (opt.bias_correction && !c.bias_corrected)
        c.notes.push_back("no bias correction: the dot diameter is unknown");
    const RimSamples rim(opt.boundary_samples);
    const auto radii = view_dot_radii(in, used, 0.5 * c.diameter_mm);
    int rounds = 0;
    const OffsetUpdate update = [&](const Intrinsics &kk, const std::vector<Pose> &pp,
                                    std::vector<std::vector<Eigen::Vector2d>> *off) {
        double change = 0.0;
        for (size_t v = 0; v < views.size(); v++)
            for (size_t i = 0; i < views[v].board.size(); i++) {
                Eigen::Vector2d o;
                if (!contour_centre_offset(kk, pp[v], views[v].board[i], radii[v][i], rim, &o))
                    o.setZero();
                change = std::max(change, (o - (*off)[v][i]).norm());
                (*off)[v][i] = o;
            }
        rounds++;
        return change;
    };
    // From the centre model the offsets settle in a few steps; near the
    // minimum, little damping lets the ill-conditioned directions of a narrow
    // lens converge too.
    SolveOptions fine = opt;
    fine.initial_lambda = 1e-8;
    std::vector<std::vector<Eigen::Vector2d>> offsets;
    for (const auto &v : views)
        offsets.emplace_back(v.board.size(), Eigen::Vector2d::Zero());
    BundleUncertainty unc;
    st = bundle_adjust(views, &offsets, map, fine, &k, &poses, c.bias_corrected ? update : nullptr, &unc);
    c.iterations += st.iterations;
    c.bias_rounds = rounds;
    c.converged = st.converged;
    c.k = k;

    // Uncertainty: sigma^2 (J^T J)^-1 over the free intrinsics, n - k degrees of freedom.
    size_t n_obs = 0;
    for (const auto &v : views)
        n_obs += 2 * v.board.size();
    c.dof = int(n_obs) - map.free_count() - 6 * int(views.size());
    const double sigma2 = c.dof > 0 ? st.squared_sum / c.dof : NAN;
    c.sigma_px = std::sqrt(sigma2);
    c.free_names = map.names;
    if (unc.information_inverse.size() > 0) {
        const Eigen::MatrixXd &s_inv = unc.information_inverse;
        c.covariance = sigma2 * s_inv;
        Eigen::VectorXd variance = c.covariance.diagonal();
        const int g = int(views.size());
        if (g >= kMinViewsForViewCovariance && unc.view_score_spread.size() > 0) {
            // Cluster-robust (by view): the views as independent draws, their
            // dots not (lm.hpp: the leverage-corrected spread of their scores).
            c.covariance_views = s_inv * unc.view_score_spread * s_inv;
            variance = variance.cwiseMax(c.covariance_views.diagonal());
        }
        // A parameter's std is the larger of the two: never the more optimistic.
        const Eigen::MatrixXd full = map.p * variance.cwiseMax(0.0).asDiagonal() * map.p.transpose();
        c.std = full.diagonal().cwiseSqrt();
    } else {
        c.std.setConstant(NAN);
        c.notes.push_back("the information matrix is singular: some parameters are not determined");
    }
    for (size_t u = 0; u < used.size() && u < unc.pose_inverse.size(); u++) {
        const Eigen::Matrix<double, 6, 1> sd = (sigma2 * unc.pose_inverse[u].diagonal()).cwiseMax(0.0).cwiseSqrt();
        c.views[size_t(used[u])].rotation_std_deg = sd.head<3>() * (180.0 / M_PI);
        c.views[size_t(used[u])].tvec_std_mm = sd.tail<3>();
    }
    clock.lap("bias lm, cov");
    fill_report(in, used, poses, offsets, opt, &c);
    clock.lap("report");
    return c;
}

} // namespace dotcal::solver
