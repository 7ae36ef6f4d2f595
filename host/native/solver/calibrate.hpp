// The whole solve: input checks, homographies, Zhang's initialisation,
// Levenberg-Marquardt with the circle-centre bias correction, uncertainty
// and the report figures.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "solver/types.hpp"

namespace dotcal::solver {

struct CalibrationInput {
    std::vector<ViewObservations> views;
    int width = 0, height = 0;
    double diameter_mm = 0.0;  // 0: unknown, estimated from the detected ellipses when they are given
    bool has_marker = false;   // dot (0, 0) is enlarged: its size is measured, not assumed
};

struct DotReport {
    int view = 0, row = 0, col = 0;
    Eigen::Vector2d pixel, corrected; // observed contour centre; the same moved by -offset
    Eigen::Vector2d offset;           // predicted contour centre minus projected centre
    Eigen::Vector2d residual;         // pixel - (projection + offset)
    Eigen::Vector2d residual_raw;     // pixel - projection
    Eigen::Vector2d board_mm, nominal_mm; // back-projected onto the board plane; nominal
    double radius_px = NAN, radius_mm = NAN;
    bool outlier = false;
};

struct ViewReport {
    bool used = false;
    std::string reason; // why a view was not used
    int dots = 0;
    double rms_px = NAN, rms_raw_px = NAN;
    Eigen::Vector3d rvec = Eigen::Vector3d::Zero(), tvec = Eigen::Vector3d::Zero();
    // standard deviations: rotation about the camera axes (deg), translation (mm)
    Eigen::Vector3d rotation_std_deg = Eigen::Vector3d::Constant(NAN), tvec_std_mm = Eigen::Vector3d::Constant(NAN);
};

struct Calibration {
    Model model = Model::OpenCV5;
    int width = 0, height = 0;
    Intrinsics k = Intrinsics::Zero(), std = Intrinsics::Zero();
    std::vector<std::string> free_names;
    Eigen::MatrixXd covariance; // over the free parameters, in free_names order
    // The same from how much the views disagree (residuals correlated within a
    // view allowed); empty with fewer than kMinViewsForViewCovariance views.
    Eigen::MatrixXd covariance_views;
    double rms_px = 0.0, rms_raw_px = 0.0, sigma_px = 0.0;
    int dof = 0, iterations = 0, bias_rounds = 0;
    bool converged = false, bias_corrected = false;
    double diameter_mm = 0.0;
    std::vector<ViewReport> views;
    std::vector<DotReport> dots;
    double phys_mean_mm = 0.0, phys_rms_mm = 0.0, phys_max_mm = 0.0;
    double radius_mean_px = 0.0, radius_std_px = NAN, radius_mean_mm = 0.0, radius_std_mm = NAN;
    double distortion_pct = 0.0;
    std::vector<std::string> notes;
};

// Below this many views the spread of the views' scores says too little to
// stand for a covariance. Python reads it from the binding
// (_native.MIN_VIEWS_FOR_VIEW_COVARIANCE) for its notes and cross-validation.
constexpr int kMinViewsForViewCovariance = 6;

// Throws std::invalid_argument naming the cause for degenerate input.
Calibration calibrate(const CalibrationInput &in, const SolveOptions &opt);

// --- stages, in their own files ---

// checks.cpp: throws on non-finite input and marks views that cannot be
// used (too few or collinear dots) in *views; throws when fewer than 3 remain.
void check_input(const CalibrationInput &in, std::vector<ViewReport> *views);
// checks.cpp: throws when all the boards are parallel to each other.
void check_not_parallel(const std::vector<Eigen::Matrix3d> &homographies, int width, int height);
// checks.cpp: the same on the refined poses.
void check_poses_not_parallel(const std::vector<Pose> &poses);
// checks.cpp: the largest angle between two boards' normals, degrees.
double widest_normal_angle_deg(const std::vector<Pose> &poses);

// report.cpp: fills per-view and per-dot figures and the seed paper's figures.
void fill_report(const CalibrationInput &in, const std::vector<int> &used, const std::vector<Pose> &poses,
                 const std::vector<std::vector<Eigen::Vector2d>> &offsets, const SolveOptions &opt, Calibration *c);

} // namespace dotcal::solver
