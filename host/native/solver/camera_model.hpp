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

// Inverse of distort by Newton's method; returns false when it does not converge.
bool undistort(const Intrinsics &k, const Eigen::Vector2d &distorted, Eigen::Vector2d *xy);

// Camera-frame point -> pixel. Jacobians are optional.
Eigen::Vector2d project(const Intrinsics &k, const Eigen::Vector3d &p_cam, JacIntrinsics *d_intr = nullptr,
                        Eigen::Matrix<double, 2, 3> *d_point = nullptr);

// Pixel -> normalised undistorted point (x, y) of the ray (x, y, 1).
bool unproject(const Intrinsics &k, const Eigen::Vector2d &uv, Eigen::Vector2d *xy);

} // namespace dotcal::solver
