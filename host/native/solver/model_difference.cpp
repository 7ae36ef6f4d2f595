#include "solver/model_difference.hpp"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dotcal::solver {

std::vector<Eigen::Vector2d> pixel_grid(int width, int height, int step)
{
    auto axis = [step](int size) {
        std::vector<double> a;
        for (int i = 0; i < size; i += step)
            a.push_back(i);
        if (a.back() != size - 1)
            a.push_back(size - 1);
        return a;
    };
    const std::vector<double> us = axis(width), vs = axis(height);
    std::vector<Eigen::Vector2d> out;
    out.reserve(us.size() * vs.size());
    for (double v : vs)
        for (double u : us)
            out.emplace_back(u, v);
    return out;
}

ModelDifference model_difference(const Intrinsics &reference, const Intrinsics &estimate, int width, int height,
                                 int step)
{
    if (width < 1 || height < 1 || step < 1)
        throw std::invalid_argument("model difference: needs a positive image size and grid step");
    std::vector<Eigen::Vector2d> pixels;
    std::vector<Eigen::Vector3d> rays;
    for (const auto &uv : pixel_grid(width, height, step)) {
        Eigen::Vector2d xy;
        // Past the fold of a strong lens no ray is defined: those pixels are left out.
        if (unproject(reference, uv, &xy)) {
            pixels.push_back(uv);
            rays.emplace_back(xy.x(), xy.y(), 1.0);
        }
    }
    if (pixels.empty())
        throw std::invalid_argument("model difference: the reference model maps no pixel of its image back onto itself");
    const size_t n = pixels.size();
    ModelDifference d;
    d.samples = int(n);
    double sum = 0.0;
    d.plain_px.resize(n);
    d.compensated_px.resize(n);
    for (size_t i = 0; i < n; i++) {
        const double e = (project(estimate, rays[i]) - pixels[i]).norm();
        sum += e * e;
        d.max_px = std::max(d.max_px, e);
        d.plain_px[i] = e;
    }
    d.rms_px = std::sqrt(sum / double(n));

    // Gauss-Newton over a rotation R of the rays, updated on the left:
    // d(R r)/dw = -[R r]x, through the estimate's analytic point Jacobian.
    Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
    Eigen::Matrix<double, 2, 3> jx;
    for (int it = 0; it < 20; it++) {
        Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
        Eigen::Vector3d g = Eigen::Vector3d::Zero();
        for (size_t i = 0; i < n; i++) {
            const Eigen::Vector3d p = rot * rays[i];
            const Eigen::Vector2d e = project(estimate, p, nullptr, &jx) - pixels[i];
            Eigen::Matrix3d cross;
            cross << 0, -p.z(), p.y(), p.z(), 0, -p.x(), -p.y(), p.x(), 0;
            const Eigen::Matrix<double, 2, 3> j = -jx * cross;
            a.noalias() += j.transpose() * j;
            g.noalias() += j.transpose() * e;
        }
        const Eigen::Vector3d w = -a.ldlt().solve(g);
        if (!w.allFinite())
            break;
        const double angle = w.norm();
        if (angle > 0)
            rot = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() * rot;
        if (angle < 1e-13)
            break;
    }
    sum = 0.0;
    for (size_t i = 0; i < n; i++) {
        const double e = (project(estimate, rot * rays[i]) - pixels[i]).norm();
        sum += e * e;
        d.max_rotation_compensated_px = std::max(d.max_rotation_compensated_px, e);
        d.compensated_px[i] = e;
    }
    d.rms_rotation_compensated_px = std::sqrt(sum / double(n));
    d.rotation_deg = Eigen::AngleAxisd(rot).angle() * 180.0 / M_PI;
    d.pixels = std::move(pixels);
    return d;
}

} // namespace dotcal::solver
