// The ground-truth renderer (firmware/hal/emu/render/) for Python.
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "bindings.hpp"
#include "convert.hpp"

extern "C" {
#include "common/target.h"
#include "firmware/hal/emu/render/board.h"
#include "firmware/hal/emu/render/camera_model.h"
#include "firmware/hal/emu/render/render.h"
#include "firmware/hal/emu/render/truth.h"
}

namespace py = pybind11;

namespace {

dc_emu_camera camera_from_dict(const py::dict &d)
{
    const dotcal::convert::Camera c = dotcal::convert::camera(d);
    dc_emu_camera cam{};
    cam.width = c.width;
    cam.height = c.height;
    cam.fx = c.fx;
    cam.fy = c.fy;
    cam.cx = c.cx;
    cam.cy = c.cy;
    cam.skew = c.skew;
    for (size_t i = 0; i < c.dist.size(); i++)
        cam.dist[i] = c.dist[i];
    cam.dist_count = static_cast<int32_t>(c.dist.size());
    char err[128];
    if (dc_emu_camera_validate(&cam, err, sizeof err) != 0)
        throw py::value_error(std::string("camera: ") + err);
    return cam;
}

dc_emu_board board_from_spec(const std::string &spec)
{
    dc_target t = dotcal::convert::target(spec);
    dc_emu_board b;
    if (dc_emu_board_init(&b, &t) != 0)
        throw py::value_error("target '" + spec + "': dots would overlap (diameter too large for the pitch)");
    return b;
}

std::vector<double> vec3(const py::object &o, const char *name)
{
    const Eigen::Vector3d v = dotcal::convert::vec3(o, name);
    return {v.x(), v.y(), v.z()};
}

dc_emu_pose pose_from(const py::object &rvec, const py::object &tvec)
{
    std::vector<double> r = vec3(rvec, "rvec"), t = vec3(tvec, "tvec");
    dc_emu_pose pose;
    dc_emu_pose_from_rvec(r.data(), t.data(), &pose);
    return pose;
}

// What each rendering call is given: the camera, the board and its pose
// (board -> camera), checked in that order.
struct Scene {
    dc_emu_camera cam;
    dc_emu_board board;
    dc_emu_pose pose;
};

Scene scene_from(const py::dict &camera, const std::string &target, const py::object &rvec, const py::object &tvec)
{
    return {camera_from_dict(camera), board_from_spec(target), pose_from(rvec, tvec)};
}

// An image of the camera's size, height x width.
template <typename Pixel> py::array_t<Pixel> image_for(const dc_emu_camera &cam)
{
    return py::array_t<Pixel>({static_cast<py::ssize_t>(cam.height), static_cast<py::ssize_t>(cam.width)});
}

bool same_camera(const dc_emu_camera &a, const dc_emu_camera &b)
{
    if (a.width != b.width || a.height != b.height || a.dist_count != b.dist_count)
        return false;
    if (a.fx != b.fx || a.fy != b.fy || a.cx != b.cx || a.cy != b.cy || a.skew != b.skew)
        return false;
    for (int i = 0; i < 8; i++)
        if (a.dist[i] != b.dist[i])
            return false;
    return true;
}

// The N x 2 array of to_image(in, i, u, v) over the rows of in, NaN in the
// rows where it returns false.
template <typename ToImage> py::array_t<double> map_rows(const dotcal::convert::Array &in, ToImage to_image)
{
    const py::ssize_t n = in.shape(0);
    py::array_t<double> out({n, static_cast<py::ssize_t>(2)});
    auto a = in.unchecked<2>();
    auto o = out.mutable_unchecked<2>();
    for (py::ssize_t i = 0; i < n; i++) {
        double u, v;
        if (!to_image(a, i, u, v))
            u = v = NAN;
        o(i, 0) = u;
        o(i, 1) = v;
    }
    return out;
}

struct renderer_deleter {
    void operator()(dc_renderer *r) const { dc_renderer_destroy(r); }
};
using renderer_ptr = std::unique_ptr<dc_renderer, renderer_deleter>;

// Renderers cache what depends on the camera only (rays, tile bounds), so
// the last few cameras are kept; a 5 Mpx camera holds about 120 MB.
dc_renderer *renderer_for(const dc_emu_camera &cam)
{
    static std::vector<renderer_ptr> cache;
    for (size_t i = 0; i < cache.size(); i++)
        if (same_camera(*dc_renderer_camera(cache[i].get()), cam)) {
            if (i != 0)
                std::swap(cache[0], cache[i]);
            return cache[0].get();
        }
    char err[160];
    renderer_ptr r(dc_renderer_create(&cam, err, sizeof err));
    if (!r)
        throw py::value_error(std::string("camera: ") + err);
    if (cache.size() >= 3)
        cache.pop_back();
    cache.insert(cache.begin(), std::move(r));
    return cache[0].get();
}

py::dict truth_dict(const dc_emu_camera &cam, const dc_emu_board &board, const dc_emu_pose &pose)
{
    size_t n = static_cast<size_t>(board.target.rows) * board.target.cols;
    std::vector<dc_dot_truth> t(n);
    dc_truth_board(&cam, &board, &pose, t.data(), n);
    py::array_t<int32_t> row(n), col(n);
    py::array_t<bool> visible(n);
    const char *names[] = {"u_centre", "v_centre", "u_contour", "v_contour", "major", "minor",
                           "angle_deg", "x_mm", "y_mm", "radius_mm"};
    std::vector<py::array_t<double>> cols;
    for (size_t k = 0; k < 10; k++)
        cols.emplace_back(n);
    for (size_t i = 0; i < n; i++) {
        row.mutable_at(i) = t[i].row;
        col.mutable_at(i) = t[i].col;
        visible.mutable_at(i) = t[i].visible != 0;
        double vals[] = {t[i].u_centre, t[i].v_centre, t[i].u_contour, t[i].v_contour, t[i].major,
                         t[i].minor,    t[i].angle_deg, t[i].x_mm,     t[i].y_mm,      t[i].radius_mm};
        for (size_t k = 0; k < 10; k++)
            cols[k].mutable_at(i) = vals[k];
    }
    py::dict d;
    d["row"] = row;
    d["col"] = col;
    for (size_t k = 0; k < 10; k++)
        d[names[k]] = cols[k];
    d["visible"] = visible;
    py::array_t<double> diameter(n);
    for (size_t i = 0; i < n; i++)
        diameter.mutable_at(i) = 2.0 * t[i].radius_mm;
    d["diameter_mm"] = diameter;
    return d;
}

dc_render_params params_from(double noise, double blur, double light, uint64_t seed, int supersample, double dark,
                             double bright, bool light_dots, double background, double texture)
{
    dc_render_params p;
    dc_render_params_default(&p);
    p.noise_sigma = noise;
    p.blur_sigma = blur;
    p.light = light;
    p.seed = seed;
    p.supersample = supersample;
    p.dark = dark;
    p.bright = bright;
    p.light_dots = light_dots ? 1 : 0;
    p.background = background;
    p.texture = texture;
    char err[128];
    if (dc_render_params_validate(&p, err, sizeof err) != 0)
        throw py::value_error(err);
    return p;
}

} // namespace

void dotcal::bind_render(py::module_ &m)
{
    m.def(
        "render_board",
        [](const py::dict &camera, const std::string &target, const py::object &rvec, const py::object &tvec,
           double noise, double blur, double light, uint64_t seed, int supersample, double dark, double bright,
           bool light_dots, double background, double texture, uint64_t noise_seed) {
            const Scene sc = scene_from(camera, target, rvec, tvec);
            dc_render_params p =
                params_from(noise, blur, light, seed, supersample, dark, bright, light_dots, background, texture);
            p.noise_seed = noise_seed;
            dc_renderer *r = renderer_for(sc.cam);
            py::array_t<uint8_t> image = image_for<uint8_t>(sc.cam);
            char err[160];
            if (dc_render_board(r, &sc.board, &sc.pose, &p, image.mutable_data(), sc.cam.width, err, sizeof err) != 0)
                throw py::value_error(err);
            return py::make_tuple(image, truth_dict(sc.cam, sc.board, sc.pose));
        },
        py::arg("camera"), py::arg("target"), py::arg("rvec"), py::arg("tvec"), py::kw_only(),
        py::arg("noise") = 2.0, py::arg("blur") = 0.8, py::arg("light") = 0.3, py::arg("seed") = 1,
        py::arg("supersample") = 8, py::arg("dark") = 40.0, py::arg("bright") = 210.0, py::arg("light_dots") = false,
        py::arg("background") = 90.0, py::arg("texture") = 0.0, py::arg("noise_seed") = 0,
        "Render a dot board (target spec) seen by camera (dict: width, height, fx, fy, cx, cy, skew, dist) at pose "
        "rvec, tvec (board -> camera, mm). Returns (uint8 image HxW, truth dict of 1-D arrays: row, col, "
        "u_centre, v_centre, u_contour, v_contour, major, minor, angle_deg, x_mm, y_mm, radius_mm, diameter_mm, "
        "visible; a coded board's big dots have their own diameter). "
        "noise: Gaussian sigma in grey levels; blur: Gaussian sigma in px; light: 0..1 uneven illumination; "
        "background: grey level around the board; texture: amplitude of its smooth texture; noise_seed: when not 0, "
        "seeds the noise alone (seed then sets the light and texture), as a camera's successive frames.");
    m.def(
        "render_board_float",
        [](const py::dict &camera, const std::string &target, const py::object &rvec, const py::object &tvec,
           double blur, double light, uint64_t seed, int supersample, double dark, double bright, bool light_dots,
           double background, double texture) {
            const Scene sc = scene_from(camera, target, rvec, tvec);
            dc_render_params p =
                params_from(0.0, blur, light, seed, supersample, dark, bright, light_dots, background, texture);
            dc_renderer *r = renderer_for(sc.cam);
            py::array_t<float> image = image_for<float>(sc.cam);
            char err[160];
            if (dc_render_board_float(r, &sc.board, &sc.pose, &p, image.mutable_data(), err, sizeof err) != 0)
                throw py::value_error(err);
            return image;
        },
        py::arg("camera"), py::arg("target"), py::arg("rvec"), py::arg("tvec"), py::kw_only(), py::arg("blur") = 0.8,
        py::arg("light") = 0.3, py::arg("seed") = 1, py::arg("supersample") = 8, py::arg("dark") = 40.0,
        py::arg("bright") = 210.0, py::arg("light_dots") = false, py::arg("background") = 90.0,
        py::arg("texture") = 0.0,
        "render_board's image before noise and rounding (float32 HxW, grey levels): the expectation of its "
        "pixels, e.g. for Cramer-Rao bounds.");
    m.def(
        "render_radiance",
        [](const py::dict &camera, const std::string &target, const py::object &rvec, const py::object &tvec,
           int supersample, double dark, double bright, bool light_dots, double background) {
            const Scene sc = scene_from(camera, target, rvec, tvec);
            dc_render_params p =
                params_from(0.0, 0.0, 0.0, 1, supersample, dark, bright, light_dots, background, 0.0);
            dc_renderer *r = renderer_for(sc.cam);
            std::vector<uint8_t> scratch(static_cast<size_t>(sc.cam.width) * sc.cam.height);
            char err[160];
            if (dc_render_board(r, &sc.board, &sc.pose, &p, scratch.data(), sc.cam.width, err, sizeof err) != 0)
                throw py::value_error(err);
            py::array_t<float> out = image_for<float>(sc.cam);
            std::copy(dc_renderer_scene(r), dc_renderer_scene(r) + scratch.size(), out.mutable_data());
            return py::make_tuple(out, static_cast<int64_t>(dc_renderer_supersampled(r)));
        },
        py::arg("camera"), py::arg("target"), py::arg("rvec"), py::arg("tvec"), py::kw_only(),
        py::arg("supersample") = 8, py::arg("dark") = 40.0, py::arg("bright") = 210.0, py::arg("light_dots") = false,
        py::arg("background") = 90.0,
        "The coverage integral alone (no blur, light, noise or rounding): (float32 image HxW, number of "
        "supersampled pixels).");
    m.def(
        "project_points",
        [](const py::dict &camera, const py::object &rvec, const py::object &tvec, const py::object &points_obj) {
            dc_emu_camera cam = camera_from_dict(camera);
            dc_emu_pose pose = pose_from(rvec, tvec);
            const auto points = dotcal::convert::rows(points_obj, "points_mm", 3);
            return map_rows(points, [&](const auto &in, py::ssize_t i, double &u, double &v) {
                double p[3];
                for (int k = 0; k < 3; k++)
                    p[k] = pose.R[3 * k] * in(i, 0) + pose.R[3 * k + 1] * in(i, 1) + pose.R[3 * k + 2] * in(i, 2) +
                           pose.t[k];
                return dc_emu_camera_project(&cam, p, &u, &v) == 0;
            });
        },
        py::arg("camera"), py::arg("rvec"), py::arg("tvec"), py::arg("points_mm"),
        "Project N x 3 board-frame points (mm) to pixels with the renderer's camera model (OpenCV's); "
        "points behind the camera give NaN.");
    m.def(
        "undistort_points",
        [](const py::dict &camera, const py::object &pixels_obj) {
            dc_emu_camera cam = camera_from_dict(camera);
            const auto pixels = dotcal::convert::rows(pixels_obj, "pixels", 2);
            return map_rows(pixels, [&](const auto &in, py::ssize_t i, double &x, double &y) {
                return dc_emu_camera_undistort(&cam, in(i, 0), in(i, 1), &x, &y) >= 0;
            });
        },
        py::arg("camera"), py::arg("pixels"),
        "Pixels (N x 2) -> normalised undistorted coordinates (x, y) by Newton iteration; NaN where the "
        "distortion cannot be inverted.");
    m.def(
        "ideal_contour_centres",
        [](const py::dict &camera, const std::string &target, const py::object &rvec, const py::object &tvec) {
            const Scene sc = scene_from(camera, target, rvec, tvec);
            return truth_dict(sc.cam, sc.board, sc.pose);
        },
        py::arg("camera"), py::arg("target"), py::arg("rvec"), py::arg("tvec"),
        "The render_board truth dict without rendering.");
}
