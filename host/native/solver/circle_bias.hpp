// Circle-centre bias: a dot's imaged contour is centred elsewhere than the
// image of the dot's centre. Predict where, by projecting the dot's rim
// through the full model and fitting a conic to it, as the detector does.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "solver/types.hpp"

namespace dotcal::solver {

// Unit-circle samples reused for every dot of a solve.
struct RimSamples {
    explicit RimSamples(int count);
    std::vector<Eigen::Vector2d> unit;
};

// Centre of the least-squares conic through the projected rim of the dot of
// radius radius_mm centred at centre_mm on the board, minus the projection of
// centre_mm. Returns false if the rim does not project to an ellipse.
bool contour_centre_offset(const Intrinsics &k, const Pose &pose, const Eigen::Vector2d &centre_mm, double radius_mm,
                           const RimSamples &rim, Eigen::Vector2d *offset);

// Centre of the algebraic least-squares conic through the points; false if
// the fit is not an ellipse.
bool fit_conic_centre(const std::vector<Eigen::Vector2d> &pts, Eigen::Vector2d *centre);

} // namespace dotcal::solver
