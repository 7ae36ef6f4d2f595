// Levenberg-Marquardt over the intrinsics and every view's pose. The normal
// equations have one 6x6 block per view, coupled only through the
// intrinsics, so each step solves the small reduced camera system
// (Schur complement) and back-substitutes the poses.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <vector>

#include "solver/param_map.hpp"
#include "solver/types.hpp"

namespace dotcal::solver {

struct BundleStats {
    int iterations = 0;
    double cost = 0.0;          // sum of the (robust) loss at the end
    double squared_sum = 0.0;   // sum of squared residuals at the end, px^2
    bool converged = false;
};

// What the final solve knows of its own precision, at its minimum. Only the
// last refinement asks for it: the earlier ones only lead there.
struct BundleUncertainty {
    // S^-1, S the undamped Schur complement over the free intrinsics: the
    // intrinsics' block of (J^T J)^-1. Empty when S is singular.
    Eigen::MatrixXd information_inverse;
    // Sum over views of e e^T, e the view's score for the free intrinsics with
    // its own pose eliminated (g_c - W V^-1 g_p), each corrected for the view's
    // own leverage (Bell and McCaffrey's CR2: e <- S^1/2 (I - M)^-1/2 S^-1/2 e,
    // M = S^-1/2 S_view S^-1/2, S_view the view's share of the information):
    // how much the views disagree about the intrinsics. S^-1 (this) S^-1 is the
    // covariance that holds however a view's residuals are correlated among
    // themselves, as long as the views are independent; the correction keeps it
    // from being optimistic with few views, each of which pulled the fit to
    // itself.
    Eigen::MatrixXd view_score_spread; // empty when it cannot be estimated
    // Per view, the pose block of (J^T J)^-1 (rotation about the camera axes in
    // rad, then translation in mm), exact for the arrow-shaped normal matrix:
    // V^-1 + V^-1 W^T S^-1 W V^-1. Multiply by sigma^2 for the covariance.
    // Empty when S is singular.
    std::vector<Eigen::Matrix<double, 6, 6>> pose_inverse;
};

// Recomputes the offsets from the current model; returns the largest change, px.
using OffsetUpdate = std::function<double(const Intrinsics &, const std::vector<Pose> &,
                                          std::vector<std::vector<Eigen::Vector2d>> *)>;

// Residual of dot i in view v: pixel - (project(centre) + offsets[v][i]).
// With an update, the offsets follow the model: they are recomputed before
// the first step and after every accepted one (their derivative is second
// order small, so it is left out of the Jacobian), and the solve only ends
// when they have settled too. With uncertainty, it is filled at the minimum.
BundleStats bundle_adjust(const std::vector<ViewObservations> &views,
                          std::vector<std::vector<Eigen::Vector2d>> *offsets, const ParamMap &map,
                          const SolveOptions &opt, Intrinsics *k, std::vector<Pose> *poses,
                          const OffsetUpdate &update = nullptr, BundleUncertainty *uncertainty = nullptr);

// Robust weight of a residual of length r (1 for the plain least squares).
double robust_weight(const SolveOptions &opt, double r);

} // namespace dotcal::solver
