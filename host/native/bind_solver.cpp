// The calibration solver for Python: _native.calibrate and helpers.
#include <Eigen/Geometry>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

#include "bindings.hpp"
#include "convert.hpp"
#include "solver/calibrate.hpp"
#include "solver/circle_bias.hpp"
#include "solver/param_map.hpp"
#include "solver/pose.hpp"

namespace py = pybind11;
using namespace dotcal::solver;
namespace cv = dotcal::convert;

namespace {

using Array = cv::Array;

ViewObservations view_from_dict(const py::handle &h, size_t v, const dc_target &t)
{
    const std::string what = "view " + std::to_string(v);
    if (!py::isinstance<py::dict>(h))
        throw cv::FieldError(what + ": expected a dict of arrays");
    const py::dict d = py::reinterpret_borrow<py::dict>(h);
    cv::Fields f(d, what);
    const auto row = f.column("row"), col = f.column("col"), u = f.column("u"), vv = f.column("v");
    std::vector<double> major, minor;
    if (f.has("major") && f.has("minor") && f.given("major")) {
        major = f.column("major");
        minor = f.column("minor");
    }
    const size_t n = row.size();
    if (col.size() != n || u.size() != n || vv.size() != n || (!major.empty() && (major.size() != n || minor.size() != n)))
        throw py::value_error(what + ": mismatched counts (row " + std::to_string(n) + ", col " +
                              std::to_string(col.size()) + ", u " + std::to_string(u.size()) + ", v " +
                              std::to_string(vv.size()) + ")");
    ViewObservations o;
    for (size_t i = 0; i < n; i++) {
        if (!std::isfinite(row[i]) || !std::isfinite(col[i]) || row[i] < 0 || col[i] < 0 || row[i] >= t.rows ||
            col[i] >= t.cols || row[i] != double(int(row[i])) || col[i] != double(int(col[i])))
            throw py::value_error(what + ": dot " + std::to_string(i) + " has a row/col outside the " +
                                  std::to_string(t.cols) + "x" + std::to_string(t.rows) + " board");
        int32_t x_um, y_um;
        dc_target_object_point(&t, int32_t(row[i]), int32_t(col[i]), &x_um, &y_um);
        o.row.push_back(int(row[i]));
        o.col.push_back(int(col[i]));
        o.board.emplace_back(x_um / 1000.0, y_um / 1000.0);
        o.diameter.push_back(nominal_diameter_mm(t, o.row.back(), o.col.back()));
        o.pixel.emplace_back(u[i], vv[i]);
    }
    o.major = major;
    o.minor = minor;
    if (f.given("weight")) {
        o.weight = f.column("weight");
        if (o.weight.size() != n)
            throw py::value_error(what + ": mismatched counts (row " + std::to_string(n) + ", weight " +
                                  std::to_string(o.weight.size()) + ")");
    }
    return o;
}

FixOptions parse_fix(const std::vector<std::string> &fix)
{
    FixOptions f;
    f.skew = false;
    for (const auto &s : fix) {
        if (s == "aspect")
            f.aspect = true;
        else if (s == "skew")
            f.skew = true;
        else if (s == "principal")
            f.principal = true;
        else if (s == "tangential")
            f.tangential = true;
        else if (s == "k3")
            f.k3 = true;
        else
            throw py::value_error("unknown --fix item '" + s + "' (aspect, skew, principal, tangential, k3)");
    }
    return f;
}

py::list dist_list(const Intrinsics &k, Model m)
{
    py::list l;
    for (int i = K1; i < (m == Model::Rational8 ? K6 + 1 : K3 + 1); i++)
        l.append(k[i]);
    return l;
}

py::dict camera_dict(const Calibration &c, const Intrinsics &k, bool with_size)
{
    py::dict d;
    if (with_size) {
        d["model"] = c.model == Model::Rational8 ? "rational8" : "opencv5";
        d["width"] = c.width;
        d["height"] = c.height;
    }
    for (int i = FX; i <= SKEW; i++)
        d[intrinsic_name(i)] = k[i];
    d["dist"] = dist_list(k, c.model);
    return d;
}

py::dict result_dict(const Calibration &c, double solve_ms)
{
    using namespace py::literals;
    py::dict r;
    r["camera"] = camera_dict(c, c.k, true);
    r["std"] = camera_dict(c, c.std, false);
    r["free_parameters"] = c.free_names;
    r["covariance"] = c.covariance;
    if (c.covariance_views.size() > 0)
        r["covariance_views"] = c.covariance_views;
    else
        r["covariance_views"] = py::none();
    r["rms_px"] = c.rms_px;
    r["rms_raw_px"] = c.rms_raw_px;
    r["sigma_px"] = c.sigma_px;
    r["dof"] = c.dof;
    r["iterations"] = c.iterations;
    r["bias_rounds"] = c.bias_rounds;
    r["converged"] = c.converged;
    r["bias_corrected"] = c.bias_corrected;
    r["diameter_mm"] = c.diameter_mm;
    r["solve_ms"] = solve_ms;
    py::list views;
    for (const auto &v : c.views) {
        py::dict d;
        d["used"] = v.used;
        d["reason"] = v.reason;
        d["dots"] = v.dots;
        d["rms_px"] = v.used ? py::object(py::float_(v.rms_px)) : py::object(py::none());
        d["rms_raw_px"] = v.used ? py::object(py::float_(v.rms_raw_px)) : py::object(py::none());
        d["rvec"] = std::vector<double>(v.rvec.data(), v.rvec.data() + 3);
        d["tvec"] = std::vector<double>(v.tvec.data(), v.tvec.data() + 3);
        d["rotation_std_deg"] = std::vector<double>(v.rotation_std_deg.data(), v.rotation_std_deg.data() + 3);
        d["tvec_std_mm"] = std::vector<double>(v.tvec_std_mm.data(), v.tvec_std_mm.data() + 3);
        views.append(d);
    }
    r["views"] = views;
    r["physical_error_mm"] = py::dict("mean"_a = c.phys_mean_mm, "rms"_a = c.phys_rms_mm, "max"_a = c.phys_max_mm);
    const std::pair<const char *, double> dot_statistics[] = {{"radius_mean_px", c.radius_mean_px},
                                                              {"radius_std_px", c.radius_std_px},
                                                              {"radius_mean_mm", c.radius_mean_mm},
                                                              {"radius_std_mm", c.radius_std_mm},
                                                              {"distortion_pct", c.distortion_pct}};
    for (const auto &[key, value] : dot_statistics)
        r[key] = value;
    r["notes"] = c.notes;

    const size_t n = c.dots.size();
    auto make = [n]() { return Array(py::ssize_t(n)); };
    const char *keys[] = {"view",        "row",         "col",        "u",          "v",           "u_corrected",
                          "v_corrected", "offset_u",    "offset_v",   "residual_u", "residual_v",  "residual_px",
                          "residual_raw_px", "radius_px", "radius_mm", "x_mm",       "y_mm",        "x_nominal_mm",
                          "y_nominal_mm", "outlier"};
    std::vector<Array> cols;
    for (size_t j = 0; j < sizeof keys / sizeof keys[0]; j++)
        cols.push_back(make());
    for (size_t i = 0; i < n; i++) {
        const DotReport &d = c.dots[i];
        const double vals[] = {double(d.view),      double(d.row),         double(d.col),    d.pixel.x(),
                               d.pixel.y(),         d.corrected.x(),       d.corrected.y(),  d.offset.x(),
                               d.offset.y(),        d.residual.x(),        d.residual.y(),   d.residual.norm(),
                               d.residual_raw.norm(), d.radius_px,         d.radius_mm,      d.board_mm.x(),
                               d.board_mm.y(),      d.nominal_mm.x(),      d.nominal_mm.y(), d.outlier ? 1.0 : 0.0};
        for (size_t j = 0; j < cols.size(); j++)
            cols[j].mutable_data()[i] = vals[j];
    }
    py::dict dots;
    for (size_t j = 0; j < cols.size(); j++)
        dots[keys[j]] = cols[j];
    r["dots"] = dots;
    return r;
}

py::dict calibrate_py(const py::list &views, const std::string &spec, int width, int height,
                      const std::string &model, const std::vector<std::string> &fix, bool bias_correction,
                      const py::object &robust, double robust_px, int boundary_samples)
{
    const dc_target t = cv::target(spec);
    SolveOptions opt;
    if (model == "opencv5")
        opt.model = Model::OpenCV5;
    else if (model == "rational8")
        opt.model = Model::Rational8;
    else
        throw py::value_error("unknown model '" + model + "' (opencv5, rational8)");
    opt.fix = parse_fix(fix);
    opt.bias_correction = bias_correction;
    if (!robust.is_none()) {
        const auto name = py::cast<std::string>(robust);
        if (name == "huber")
            opt.robust = RobustLoss::Huber;
        else if (name == "cauchy")
            opt.robust = RobustLoss::Cauchy;
        else if (name != "none")
            throw py::value_error("unknown robust loss '" + name + "' (huber, cauchy)");
    }
    if (!(robust_px > 0))
        throw py::value_error("robust_px must be positive");
    if (boundary_samples < 8 || boundary_samples > 4096)
        throw py::value_error("boundary_samples must be in 8..4096");
    opt.robust_px = robust_px;
    opt.boundary_samples = boundary_samples;
    CalibrationInput in;
    in.width = width;
    in.height = height;
    in.diameter_mm = t.diameter_um / 1000.0;
    in.has_marker = t.has_marker != 0;
    for (size_t v = 0; v < views.size(); v++)
        in.views.push_back(view_from_dict(views[v], v, t));
    Calibration c;
    double ms = 0.0;
    {
        py::gil_scoped_release release;
        const auto t0 = std::chrono::steady_clock::now();
        c = calibrate(in, opt);
        ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
    return result_dict(c, ms);
}

Array contour_offsets_py(const py::object &camera, const py::object &rvec_obj, const py::object &tvec_obj,
                         const py::object &board_obj, double radius_mm, int samples)
{
    const Intrinsics k = cv::intrinsics(cv::camera(camera));
    const Eigen::Vector3d rvec = cv::vec3(rvec_obj, "rvec"), tvec = cv::vec3(tvec_obj, "tvec");
    const Array board_xy = cv::rows(board_obj, "board_xy", 2);
    if (samples < 8 || samples > 100000 || !(radius_mm > 0))
        throw py::value_error("need samples in 8..100000 and a positive radius");
    Pose p;
    const double angle = rvec.norm();
    p.rotation = angle > 0 ? Eigen::AngleAxisd(angle, rvec / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
    p.translation = tvec;
    const RimSamples rim(samples);
    const py::ssize_t n = board_xy.shape(0);
    Array out({n, py::ssize_t(2)});
    auto in = board_xy.unchecked<2>();
    for (py::ssize_t i = 0; i < n; i++) {
        Eigen::Vector2d off;
        if (!contour_centre_offset(k, p, Eigen::Vector2d(in(i, 0), in(i, 1)), radius_mm, rim, &off))
            off.setConstant(NAN);
        out.mutable_at(i, 0) = off.x();
        out.mutable_at(i, 1) = off.y();
    }
    return out;
}

} // namespace

void dotcal::bind_solver(py::module_ &m)
{
    m.def("calibrate", &calibrate_py, py::arg("views"), py::arg("target_spec"), py::arg("width"), py::arg("height"),
          py::arg("model") = "opencv5", py::arg("fix") = std::vector<std::string>{"skew"},
          py::arg("bias_correction") = true, py::arg("robust") = py::none(), py::arg("robust_px") = 1.0,
          py::arg("boundary_samples") = 12,
          "Calibrate from detected dots. views: list of dicts of 1-D arrays row, col, u, v (optionally "
          "major, minor: ellipse diameters in px; weight: relative inverse variance of each dot's centre, "
          "scaled to a mean of 1). Returns a dict (camera, std, rms_px, rms_raw_px, views, "
          "physical_error_mm, radius_*, distortion_pct, dots: dict of arrays). Raises ValueError naming the "
          "cause for degenerate input.");
    m.def(
        "parameter_map", [](const std::vector<std::string> &names) { return Eigen::MatrixXd(ParamMap(names).p); },
        py::arg("free_parameters"),
        "The 13 x k matrix P of the solver's parameter map, full intrinsics = base + P q: column j says "
        "which of fx fy cx cy skew k1 k2 p1 p2 k3 k4 k5 k6 free parameter j (a result's free_parameters; "
        "'f' is fx and fy as one) moves. Raises ValueError for an unknown or repeated name.");
    m.attr("MIN_VIEWS_FOR_VIEW_COVARIANCE") = kMinViewsForViewCovariance;
    m.def("contour_centre_offsets", &contour_offsets_py, py::arg("camera"), py::arg("rvec"), py::arg("tvec"),
          py::arg("board_xy"), py::arg("radius_mm"), py::arg("samples") = 48,
          "Predicted contour centre minus projected dot centre (N x 2, px) for dots at board_xy (mm).");
}
