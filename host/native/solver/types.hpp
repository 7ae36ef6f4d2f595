// Plain data shared by the solver's stages.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "solver/camera_model.hpp"

namespace dotcal::solver {

struct Pose {
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity(); // board -> camera
    Eigen::Vector3d translation = Eigen::Vector3d::Zero();  // mm
};

// Which parameters stay at their initial value (or tied, for aspect).
struct FixOptions {
    bool aspect = false;     // fy = fx
    bool skew = true;        // skew = 0, as in OpenCV
    bool principal = false;  // cx, cy at the image centre
    bool tangential = false; // p1 = p2 = 0
    bool k3 = false;         // k3 = 0
};

enum class Model { OpenCV5, Rational8 };
enum class RobustLoss { None, Huber, Cauchy };

struct SolveOptions {
    Model model = Model::OpenCV5;
    FixOptions fix;
    bool bias_correction = true;
    RobustLoss robust = RobustLoss::None;
    double robust_px = 1.0;         // scale of the robust loss
    int boundary_samples = 12;      // points on each dot's rim for the bias prediction
    int max_iterations = 200;
    double relative_tolerance = 1e-10; // stop when a step lowers the cost by less than this share
    double offset_tolerance_px = 1e-6; // ... and the bias offsets moved less than this
    double initial_lambda = 1e-4;      // Levenberg-Marquardt damping of the first step
};

// One view's dots; all vectors have the same length.
struct ViewObservations {
    std::vector<int> row, col;
    std::vector<Eigen::Vector2d> board; // dot centre on the board, mm
    std::vector<Eigen::Vector2d> pixel; // observed contour centre, px
    std::vector<double> major, minor;   // detected ellipse diameters, px (may be empty)
    // Each dot's diameter on the target, mm (nominal_diameter_mm; a coded board's big
    // dots are larger). Empty, or 0 for a dot: the calibration's one diameter.
    std::vector<double> diameter;
    // Relative inverse variance of each dot's centre (empty: all 1). Scaled so the
    // mean over all dots is 1, sigma_px is then the error of an average dot.
    std::vector<double> weight;
};

} // namespace dotcal::solver
