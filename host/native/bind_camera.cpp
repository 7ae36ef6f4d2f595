// The product's camera model for Python (dotcal.camera.Camera calls these):
// the solver's own model (solver/camera_model), so everything the host
// computes with a camera - the flashed undistortion table, the work-plane
// pose, the drift check, exports, uncertainty - uses the model that was fitted.
#include <Eigen/Geometry>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <cmath>
#include <set>
#include <string>
#include <utility>

#include "bindings.hpp"
#include "convert.hpp"
#include "solver/model_difference.hpp"
#include "solver/pose.hpp"

namespace py = pybind11;
using namespace dotcal::solver;
namespace cv = dotcal::convert;

namespace {

using Array = cv::Array;

Intrinsics model_of(const py::object &camera, cv::Camera *spec = nullptr)
{
    const cv::Camera c = cv::camera(camera);
    if (spec)
        *spec = c;
    return cv::intrinsics(c);
}

py::object project_py(const py::object &camera, const py::object &points, bool jacobians)
{
    const Intrinsics k = model_of(camera);
    const Array pts = cv::rows(points, "points", 3);
    const py::ssize_t n = pts.shape(0);
    Array uv({n, py::ssize_t(2)});
    Array d_intr, d_point;
    if (jacobians) {
        d_intr = Array({n, py::ssize_t(2), py::ssize_t(kIntrinsicCount)});
        d_point = Array({n, py::ssize_t(2), py::ssize_t(3)});
    }
    auto in = pts.unchecked<2>();
    auto out = uv.mutable_unchecked<2>();
    JacIntrinsics ji;
    Eigen::Matrix<double, 2, 3> jp;
    for (py::ssize_t i = 0; i < n; i++) {
        const Eigen::Vector3d p(in(i, 0), in(i, 1), in(i, 2));
        // A point behind the camera has no image; NaN rather than its mirror image.
        const bool front = p.z() > 0.0;
        Eigen::Vector2d q = Eigen::Vector2d::Constant(NAN);
        if (front)
            q = project(k, p, jacobians ? &ji : nullptr, jacobians ? &jp : nullptr);
        out(i, 0) = q.x();
        out(i, 1) = q.y();
        if (jacobians) {
            auto di = d_intr.mutable_unchecked<3>();
            auto dp = d_point.mutable_unchecked<3>();
            for (int r = 0; r < 2; r++) {
                for (int c = 0; c < kIntrinsicCount; c++)
                    di(i, r, c) = front ? ji(r, c) : NAN;
                for (int c = 0; c < 3; c++)
                    dp(i, r, c) = front ? jp(r, c) : NAN;
            }
        }
    }
    if (jacobians)
        return py::make_tuple(uv, d_intr, d_point);
    py::object plain = uv;
    return plain;
}

py::tuple unproject_py(const py::object &camera, const py::object &pixels)
{
    const Intrinsics k = model_of(camera);
    const Array px = cv::rows(pixels, "pixels", 2);
    const py::ssize_t n = px.shape(0);
    Array xy({n, py::ssize_t(2)});
    py::array_t<bool> valid(n);
    auto in = px.unchecked<2>();
    auto out = xy.mutable_unchecked<2>();
    auto ok = valid.mutable_unchecked<1>();
    for (py::ssize_t i = 0; i < n; i++) {
        Eigen::Vector2d p;
        const bool good = unproject_checked(k, Eigen::Vector2d(in(i, 0), in(i, 1)), &p).valid();
        ok(i) = good;
        out(i, 0) = good ? p.x() : NAN;
        out(i, 1) = good ? p.y() : NAN;
    }
    return py::make_tuple(xy, valid);
}

Array distort_py(const py::object &camera, const py::object &points)
{
    const Intrinsics k = model_of(camera);
    const Array xy = cv::rows(points, "xy", 2);
    const py::ssize_t n = xy.shape(0);
    Array out({n, py::ssize_t(2)});
    auto in = xy.unchecked<2>();
    auto o = out.mutable_unchecked<2>();
    for (py::ssize_t i = 0; i < n; i++) {
        const Eigen::Vector2d d = distort(k, Eigen::Vector2d(in(i, 0), in(i, 1)));
        o(i, 0) = d.x();
        o(i, 1) = d.y();
    }
    return out;
}

Array pairs(const std::vector<Eigen::Vector2d> &v)
{
    Array a({py::ssize_t(v.size()), py::ssize_t(2)});
    auto o = a.mutable_unchecked<2>();
    for (size_t i = 0; i < v.size(); i++) {
        o(py::ssize_t(i), 0) = v[i].x();
        o(py::ssize_t(i), 1) = v[i].y();
    }
    return a;
}

py::dict board_pose_py(const py::object &camera, const std::string &spec, const py::dict &dots, bool bias_correction,
                       int boundary_samples)
{
    const Intrinsics k = model_of(camera);
    const dc_target t = cv::target(spec);
    if (boundary_samples < 8 || boundary_samples > 4096)
        throw py::value_error("boundary_samples must be in 8..4096");
    cv::Fields f(dots, "dots");
    const auto row = f.column("row"), col = f.column("col"), u = f.column("u"), v = f.column("v");
    const size_t n = row.size();
    if (col.size() != n || u.size() != n || v.size() != n)
        f.fail("'row', 'col', 'u' and 'v' must have the same length");
    ViewObservations o;
    std::set<std::pair<int, int>> seen;
    for (size_t i = 0; i < n; i++) {
        if (!(row[i] >= 0 && row[i] < t.rows && col[i] >= 0 && col[i] < t.cols) || row[i] != std::floor(row[i]) ||
            col[i] != std::floor(col[i]))
            f.fail("dot " + std::to_string(i) + " has a row/col outside the " + std::to_string(t.cols) + "x" +
                   std::to_string(t.rows) + " board");
        const int r = int(row[i]), c = int(col[i]);
        if (!seen.insert({r, c}).second)
            f.fail("dot (row " + std::to_string(r) + ", col " + std::to_string(c) + ") appears twice");
        int32_t x_um, y_um;
        dc_target_object_point(&t, r, c, &x_um, &y_um);
        o.row.push_back(r);
        o.col.push_back(c);
        o.board.emplace_back(x_um / 1000.0, y_um / 1000.0);
        o.pixel.emplace_back(u[i], v[i]);
    }
    if (f.given("major") && f.given("minor")) {
        o.major = f.column("major");
        o.minor = f.column("minor");
        if (o.major.size() != n || o.minor.size() != n)
            f.fail("'major' and 'minor' must have one entry per dot");
    }
    // Without a stated diameter the dots are taken as half the pitch across, as the renderer draws them.
    const double radius = (t.diameter_um ? t.diameter_um : t.pitch_um / 2.0) / 2000.0;
    PoseOptions opt;
    opt.bias_correction = bias_correction;
    opt.boundary_samples = boundary_samples;
    const PoseResult r = solve_board_pose(k, o.board, o.pixel, dot_radii(o, radius, t.has_marker != 0), opt);
    const Eigen::AngleAxisd aa(r.pose.rotation);
    py::dict d;
    d["rotation"] = Eigen::Matrix3d(r.pose.rotation);
    d["translation"] = Eigen::Vector3d(r.pose.translation);
    d["rvec"] = Eigen::Vector3d(aa.axis() * aa.angle());
    d["residuals"] = pairs(r.residuals);
    d["offsets"] = pairs(r.offsets);
    d["board_mm"] = pairs(r.board_mm);
    d["rms_px"] = r.rms_px;
    d["iterations"] = r.iterations;
    d["bias_rounds"] = r.bias_rounds;
    return d;
}

py::dict model_difference_py(const py::object &reference, const py::object &estimate, int step, bool per_pixel)
{
    cv::Camera ref;
    const Intrinsics kr = model_of(reference, &ref);
    const Intrinsics ke = model_of(estimate);
    if (step < 1)
        throw py::value_error("step must be at least 1 px");
    ModelDifference md;
    {
        py::gil_scoped_release release;
        md = model_difference(kr, ke, ref.width, ref.height, step);
    }
    using namespace py::literals;
    py::dict d("rms_px"_a = md.rms_px, "max_px"_a = md.max_px,
               "rms_rotation_compensated_px"_a = md.rms_rotation_compensated_px,
               "max_rotation_compensated_px"_a = md.max_rotation_compensated_px, "rotation_deg"_a = md.rotation_deg);
    d["samples"] = md.samples;
    if (per_pixel) {
        py::array_t<double> px({py::ssize_t(md.samples), py::ssize_t(2)});
        auto w = px.mutable_unchecked<2>();
        for (int i = 0; i < md.samples; i++) {
            w(i, 0) = md.pixels[size_t(i)].x();
            w(i, 1) = md.pixels[size_t(i)].y();
        }
        d["pixels"] = px;
        d["plain_px"] = py::array_t<double>(py::ssize_t(md.samples), md.plain_px.data());
        d["rotation_compensated_px"] = py::array_t<double>(py::ssize_t(md.samples), md.compensated_px.data());
    }
    return d;
}

} // namespace

void dotcal::bind_camera(py::module_ &m)
{
    m.def(
        "camera_check", [](const py::object &camera) { return cv::camera_dict(cv::camera(camera)); },
        py::arg("camera"),
        "The camera dict checked and normalised (width, height, fx, fy, cx, cy, skew, dist, model); "
        "FieldError (a ValueError) naming a missing or bad field.");
    m.def("camera_project", &project_py, py::arg("camera"), py::arg("points"), py::arg("jacobians") = false,
          "Camera-frame points (N x 3) -> pixels (N x 2), NaN behind the camera. With jacobians: (pixels, "
          "d pixel / d intrinsics N x 2 x 13 in the order fx fy cx cy skew k1 k2 p1 p2 k3 k4 k5 k6, "
          "d pixel / d point N x 2 x 3), analytic.");
    m.def("camera_unproject", &unproject_py, py::arg("camera"), py::arg("pixels"),
          "Pixels (N x 2) -> (normalised undistorted points N x 2, valid N bools): valid where the "
          "inversion converged on the unfolded side of the distortion; NaN elsewhere.");
    m.def("camera_distort", &distort_py, py::arg("camera"), py::arg("xy"),
          "Normalised undistorted points (N x 2) -> normalised distorted points (N x 2).");
    m.def("board_pose", &board_pose_py, py::arg("camera"), py::arg("target"), py::arg("dots"),
          py::arg("bias_correction") = true, py::arg("boundary_samples") = 48,
          "The board's pose from one view's dots (dict of 1-D arrays row, col, u, v; major, minor "
          "optional): dict rotation (3x3, board -> camera), translation (mm), rvec, residuals, offsets, "
          "board_mm (N x 2 each), rms_px, iterations, bias_rounds. ValueError naming the cause for "
          "degenerate input.");
    m.def("model_difference", &model_difference_py, py::arg("reference"), py::arg("estimate"),
          py::arg("step") = 16, py::arg("per_pixel") = false,
          "How far the estimate puts the reference's rays, over a grid of the reference's image every "
          "step px: dict rms_px, max_px, rms_rotation_compensated_px, max_rotation_compensated_px, "
          "rotation_deg, samples; with per_pixel also pixels (N x 2), plain_px and "
          "rotation_compensated_px (N each).");
}
