// How far apart two camera models put the same ray over an image, in pixels:
// the accuracy figure of every test and of the demo (mrcal's projection
// difference, plain and with the best small rotation of the camera frame removed).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "solver/camera_model.hpp"

namespace dotcal::solver {

struct ModelDifference {
    double rms_px = 0.0, max_px = 0.0;
    double rms_rotation_compensated_px = 0.0, max_rotation_compensated_px = 0.0;
    double rotation_deg = 0.0; // size of the removed rotation
    int samples = 0;           // pixels compared: where the reference model is invertible
    // Per compared pixel, for maps: the pixel and its two differences.
    std::vector<Eigen::Vector2d> pixels;
    std::vector<double> plain_px, compensated_px;
};

// Pixels every step px along both axes, the last row and column included, so
// the corners are always compared.
std::vector<Eigen::Vector2d> pixel_grid(int width, int height, int step);

// For every grid pixel of the reference's image, the reference's ray is
// projected by the estimate; the distance to the pixel is the difference there.
// Throws std::invalid_argument when the reference inverts at no pixel.
ModelDifference model_difference(const Intrinsics &reference, const Intrinsics &estimate, int width, int height,
                                 int step);

} // namespace dotcal::solver
