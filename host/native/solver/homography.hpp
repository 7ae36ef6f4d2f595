// Plane-to-image homographies: normalised DLT, then Gauss-Newton on the
// image-space reprojection error.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace dotcal::solver {

// board: Nx2 board points (mm); image: Nx2 pixels; N >= 4, not collinear.
// Returns false when the DLT system is degenerate.
bool fit_homography(const std::vector<Eigen::Vector2d> &board, const std::vector<Eigen::Vector2d> &image,
                    Eigen::Matrix3d *h);

} // namespace dotcal::solver
