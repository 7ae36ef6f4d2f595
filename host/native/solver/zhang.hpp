// Closed-form initialisation after Zhang (2000): intrinsics from the
// homographies, each view's pose, and a linear estimate of k1 k2.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "solver/types.hpp"

namespace dotcal::solver {

// Fills fx fy cx cy skew of *k (distortion left untouched). Returns false
// and writes the cause into *err when no valid camera satisfies the views.
bool zhang_intrinsics(const std::vector<Eigen::Matrix3d> &homographies, int width, int height,
                      const FixOptions &fix, Intrinsics *k, std::string *err);

// The pose of a plane seen through homography h with intrinsics k (distortion ignored).
Pose pose_from_homography(const Intrinsics &k, const Eigen::Matrix3d &h);

// Linear least squares for k1, k2 given the poses (Zhang's section 3.3).
void estimate_radial_distortion(const std::vector<ViewObservations> &views, const std::vector<Pose> &poses,
                                Intrinsics *k);

} // namespace dotcal::solver
