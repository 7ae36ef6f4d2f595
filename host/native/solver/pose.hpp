// The pose of one view of the board with a known camera: the work-plane
// pose flashed into a camera and the drift check both need it.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "solver/types.hpp"

extern "C" {
#include "common/target.h"
}

namespace dotcal::solver {

struct PoseOptions {
    bool bias_correction = true;  // correct each contour centre for the tilt of its dot
    int boundary_samples = 48;    // rim points per dot for the correction
    int max_iterations = 50;      // Levenberg-Marquardt steps per refinement
    int max_bias_rounds = 8;      // refinements with freshly predicted offsets
    double offset_tolerance_px = 1e-7; // the rounds end when no offset moves more
};

struct PoseResult {
    Pose pose;
    std::vector<Eigen::Vector2d> offsets;   // predicted contour centre minus projected centre, px
    std::vector<Eigen::Vector2d> residuals; // pixel - offset - projection, px
    std::vector<Eigen::Vector2d> board_mm;  // corrected centres back-projected onto the board (NaN if not)
    double rms_px = 0.0;
    int iterations = 0;
    int bias_rounds = 0;
};

// board: dot centres on the board (mm); pixels: observed contour centres;
// radius_mm: each dot's radius (used by the correction). A normalised DLT on
// the undistorted centres starts Levenberg-Marquardt on the reprojection error
// in pixels (analytic Jacobian); with the correction, the offsets are
// predicted from the current pose and the pose refined again until they
// settle. Throws std::invalid_argument naming the cause: fewer than 4 dots,
// collinear dots, a dot outside the model's valid field, a board seen edge-on.
PoseResult solve_board_pose(const Intrinsics &k, const std::vector<Eigen::Vector2d> &board,
                            const std::vector<Eigen::Vector2d> &pixels, const std::vector<double> &radius_mm,
                            const PoseOptions &opt);

// Intersection of the ray through pixel uv with the board plane, in board mm.
bool back_project(const Intrinsics &k, const Pose &p, const Eigen::Vector2d &uv, Eigen::Vector2d *board);

// Dot (row, col)'s diameter on the target in mm, 0 when the spec gives none:
// common/target.c's rule (dc_target_dot_diameter_um: DIAMETER, a coded board's
// big dots 3/2 of it), the one every stage and binding uses.
double nominal_diameter_mm(const dc_target &t, int row, int col);

// Each dot's radius: half its own diameter (o.diameter) where it is known,
// else radius_mm; an enlarged marker dot (row 0, col 0 when has_marker) is
// sized relative to the others from the detected ellipses (major, minor;
// nominal when they are not given), since a printed marker's size is not in
// the spec.
std::vector<double> dot_radii(const ViewObservations &o, double radius_mm, bool has_marker);

} // namespace dotcal::solver
