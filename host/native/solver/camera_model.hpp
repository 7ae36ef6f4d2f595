// OpenCV's camera model (pinhole + k1 k2 p1 p2 k3 [k4 k5 k6]) with analytic
// Jacobians, so every result can be pasted into OpenCV, ROS or MATLAB.
#pragma once

#include <Eigen/Core>

namespace dotcal::solver {

// Layout of the full intrinsic vector; which entries are free is decided
// by the parameter map (param_map.hpp).
enum Intrinsic { FX = 0, FY, CX, CY, SKEW, K1, K2, P1, P2, K3, K4, K5, K6, kIntrinsicCount };

using Intrinsics = Eigen::Matrix<double, kIntrinsicCount, 1>;
using JacIntrinsics = Eigen::Matrix<double, 2, kIntrinsicCount>;

// Normalised image point (x, y) = (X/Z, Y/Z) -> distorted normalised point.
// d_xy: d(distorted)/d(x, y); d_dist: d(distorted)/d(k1..k6, p1, p2), columns in
// Intrinsic order starting at K1 (8 columns).
Eigen::Vector2d distort(const Intrinsics &k, const Eigen::Vector2d &xy, Eigen::Matrix2d *d_xy = nullptr,
                        Eigen::Matrix<double, 2, 8> *d_dist = nullptr);

// How the inversion of the distortion at one point ended. A point is valid
// when Newton's method converged and the solution lies on the unfolded side of
// the distortion (the Jacobian keeps its orientation on the way out from the
// centre): past the fold a strong lens maps a second, wrong ray onto a pixel.
struct Inversion {
    bool converged = false;
    bool unfolded = false;
    bool valid() const { return converged && unfolded; }
};

// True when the rational model's denominator 1 + k4 r^2 + k5 r^4 + k6 r^6
// stays positive for every r^2 in [0, r2_max]. Where it reaches zero the
// model has a pole; a numerator root cancelling it keeps the centres in place
// but leaves a spike no lens has, where a dot's rim (and so its bias offset)
// is projected through nonsense.
bool denominator_positive(const Intrinsics &k, double r2_max);

// Inverse of distort by damped Newton iteration started at the distorted point.
Inversion undistort_checked(const Intrinsics &k, const Eigen::Vector2d &distorted, Eigen::Vector2d *xy);
// The same, true when valid.
bool undistort(const Intrinsics &k, const Eigen::Vector2d &distorted, Eigen::Vector2d *xy);

// Camera-frame point -> pixel. Jacobians are optional.
Eigen::Vector2d project(const Intrinsics &k, const Eigen::Vector3d &p_cam, JacIntrinsics *d_intr = nullptr,
                        Eigen::Matrix<double, 2, 3> *d_point = nullptr);

// Pixel <-> normalised distorted point: the affine part of the model.
Eigen::Vector2d pixel_to_distorted(const Intrinsics &k, const Eigen::Vector2d &uv);

// Pixel -> normalised undistorted point (x, y) of the ray (x, y, 1).
Inversion unproject_checked(const Intrinsics &k, const Eigen::Vector2d &uv, Eigen::Vector2d *xy);
// The same, true when valid.
bool unproject(const Intrinsics &k, const Eigen::Vector2d &uv, Eigen::Vector2d *xy);

} // namespace dotcal::solver
