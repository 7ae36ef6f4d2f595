// Python bindings of the camera's dot detector (firmware/vision): the same C
// code as on the camera, so a laptop gets the camera's numbers exactly.
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "bindings.hpp"
#include "convert.hpp"

extern "C" {
#include "common/arena.h"
#include "common/image.h"
#include "common/target.h"
#include "firmware/vision/blobs.h"
#include "firmware/vision/detect.h"
}

namespace py = pybind11;

namespace {

constexpr uint32_t kMaxBlobs = 16384;

double q16_to_double(dc_q16 v) { return static_cast<double>(v) / 65536.0; }

dc_polarity parse_polarity(const std::string &name)
{
    if (name == "any")
        return DC_POLARITY_ANY;
    if (name == "dark")
        return DC_POLARITY_DARK;
    if (name == "light")
        return DC_POLARITY_LIGHT;
    throw py::value_error("polarity must be 'any', 'dark' or 'light', not '" + name + "'");
}

const char *polarity_name(uint8_t p) { return p == DC_POLARITY_LIGHT ? "light" : "dark"; }

dc_target parse_target_spec(const std::string &spec) { return dotcal::convert::target(spec); }

// A grey image as a view: 2-D uint8 with unit column stride (copied once
// into a C-contiguous array otherwise).
struct grey_view {
    py::array_t<uint8_t> keep;
    dc_image img{};
};

grey_view view_of(const py::array &arr)
{
    if (arr.ndim() != 2)
        throw py::value_error("image must be a 2-D (height x width) array");
    if (!arr.dtype().is(py::dtype::of<uint8_t>()))
        throw py::type_error("image must be uint8 grey levels");
    grey_view v;
    if (arr.strides(1) != 1 || arr.strides(0) < arr.shape(1))
        v.keep = py::array_t<uint8_t, py::array::c_style>::ensure(arr);
    else
        v.keep = py::reinterpret_borrow<py::array_t<uint8_t>>(arr);
    if (!v.keep)
        throw py::value_error("image cannot be viewed as uint8 rows");
    const auto h = v.keep.shape(0), w = v.keep.shape(1);
    if (h <= 0 || w <= 0)
        throw py::value_error("image is empty (" + std::to_string(w) + "x" + std::to_string(h) + ")");
    if (w > DC_IMAGE_MAX_WIDTH || h > DC_IMAGE_MAX_HEIGHT)
        throw py::value_error("image size " + std::to_string(w) + "x" + std::to_string(h) + " is over the limit of " +
                              std::to_string(DC_IMAGE_MAX_WIDTH) + "x" + std::to_string(DC_IMAGE_MAX_HEIGHT));
    dc_image_init(&v.img, static_cast<int32_t>(w), static_cast<int32_t>(h), static_cast<int32_t>(v.keep.strides(0)),
                  v.keep.data());
    return v;
}

// One arena per thread, grown when a larger frame arrives: the camera
// allocates once at start-up; the binding allocates once per size.
std::vector<uint8_t> &arena_buffer(size_t bytes)
{
    thread_local std::vector<uint8_t> buffer;
    if (buffer.size() < bytes)
        buffer.assign(bytes, 0);
    return buffer;
}

bool same_target(const dc_target &a, const dc_target &b)
{
    return a.kind == b.kind && a.cols == b.cols && a.rows == b.rows && a.pitch_um == b.pitch_um &&
           a.diameter_um == b.diameter_um && a.has_marker == b.has_marker && a.coded == b.coded;
}

// One detector per thread, set up again only when the board changes (the
// camera's SET_TARGET), so a coded board's table is built once per board.
const dc_detector &detector_for(const dc_target &target)
{
    thread_local std::unique_ptr<dc_detector> det;
    if (!det || !same_target(det->target, target)) {
        if (!det)
            det = std::make_unique<dc_detector>();
        if (dc_detector_init(det.get(), &target) != 0)
            throw py::value_error("invalid target");
    }
    return *det;
}

py::dict ellipse_dict(const dc_blob &b)
{
    py::dict d;
    d["u"] = q16_to_double(b.u);
    d["v"] = q16_to_double(b.v);
    d["major"] = q16_to_double(b.major);
    d["minor"] = q16_to_double(b.minor);
    d["angle_deg"] = q16_to_double(b.angle_deg);
    d["contrast"] = static_cast<int>(b.contrast);
    d["edge_points"] = static_cast<int>(b.edge_points);
    d["residual"] = q16_to_double(b.residual);
    d["polarity"] = polarity_name(b.polarity);
    d["clipped"] = b.clipped != 0;
    return d;
}

py::list find_blobs(const py::array &image, const std::string &polarity, int min_radius, int max_radius)
{
    grey_view v = view_of(image);
    dc_blob_params params{parse_polarity(polarity), min_radius, max_radius};
    size_t bytes = dc_find_blobs_arena_bytes(v.img.width, v.img.height, kMaxBlobs);
    std::vector<dc_blob> blobs(kMaxBlobs);
    int32_t n;
    {
        py::gil_scoped_release release;
        std::vector<uint8_t> &buffer = arena_buffer(bytes);
        dc_arena arena;
        dc_arena_init(&arena, buffer.data(), bytes);
        n = dc_find_blobs(&v.img, &params, &arena, blobs.data(), kMaxBlobs);
    }
    if (n == DC_BLOBS_E_ARENA)
        throw std::runtime_error("dc_find_blobs: arena too small");
    if (n < 0)
        throw py::value_error("dc_find_blobs: invalid image");
    py::list out;
    for (int32_t i = 0; i < n; i++)
        out.append(ellipse_dict(blobs[static_cast<size_t>(i)]));
    return out;
}

const char *status_name(dc_detect_status s)
{
    switch (s) {
    case DC_DETECT_FOUND: return "found";
    case DC_DETECT_PARTIAL: return "partial";
    default: return "not_found";
    }
}

py::dict detect(const py::array &image, const std::string &spec, const std::string &polarity, bool allow_partial)
{
    grey_view v = view_of(image);
    dc_target target = parse_target_spec(spec);
    dc_detect_params params{parse_polarity(polarity), static_cast<uint8_t>(allow_partial ? 1 : 0)};
    size_t bytes = dc_detect_arena_bytes(v.img.width, v.img.height, &target);
    std::vector<dc_dot> dots(dc_target_dot_count(&target));
    dc_detect_result res{};
    double ms;
    {
        const dc_detector &det = detector_for(target);
        py::gil_scoped_release release;
        std::vector<uint8_t> &buffer = arena_buffer(bytes);
        dc_arena arena;
        dc_arena_init(&arena, buffer.data(), bytes);
        auto t0 = std::chrono::steady_clock::now();
        dc_detector_run(&det, &v.img, &params, &arena, dots.data(), static_cast<uint32_t>(dots.size()), &res);
        auto t1 = std::chrono::steady_clock::now();
        ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    }
    py::list out;
    for (uint32_t i = 0; i < res.dot_count; i++) {
        py::dict d = ellipse_dict(dots[i].ellipse);
        d["row"] = static_cast<int>(dots[i].row);
        d["col"] = static_cast<int>(dots[i].col);
        out.append(d);
    }
    py::dict r;
    r["found"] = res.status == DC_DETECT_FOUND;
    r["status"] = status_name(res.status);
    if (res.status == DC_DETECT_NOT_FOUND)
        r["reason"] = dc_detect_reason_text(res.reason);
    else
        r["reason"] = py::none();
    r["width"] = v.img.width;
    r["height"] = v.img.height;
    r["dots"] = out;
    r["candidate_count"] = res.candidate_count;
    r["arena_peak"] = res.arena_peak;
    r["arena_bytes"] = bytes;
    if (target.coded) {
        py::dict c;
        c["read"] = res.coded_read;
        c["misread"] = res.coded_misread;
        c["thin"] = res.coded_thin;
        r["coded"] = c;
    } else {
        r["coded"] = py::none();
    }
    r["detect_ms"] = ms;
    return r;
}

size_t detect_arena_bytes(int width, int height, const std::string &spec)
{
    dc_target target = parse_target_spec(spec);
    size_t bytes = dc_detect_arena_bytes(width, height, &target);
    if (bytes == 0)
        throw py::value_error("frame size " + std::to_string(width) + "x" + std::to_string(height) +
                              " is not supported");
    return bytes;
}

} // namespace

void dotcal::bind_vision(py::module_ &m)
{
    m.def("find_blobs", &find_blobs, py::arg("image"), py::arg("polarity") = "any", py::arg("min_radius") = 0,
          py::arg("max_radius") = 0,
          "Dot candidates of a uint8 grey image (H x W): list of dicts with u, v, major, minor (full axes, px),\n"
          "angle_deg, residual (px), contrast, edge_points and polarity. Pixel centres at integers.");
    m.def("detect", &detect, py::arg("image"), py::arg("target"), py::arg("polarity") = "any",
          py::arg("allow_partial") = false,
          "Detect and order the board's dots: dict with found, status ('found', 'partial', 'not_found'),\n"
          "reason (text or None), dots (row, col, u, v, major, minor, angle_deg, contrast, edge_points,\n"
          "residual), candidate_count, arena_peak, arena_bytes, detect_ms (the native call alone) and coded\n"
          "(a coded board's located lattice: dots read big or small, misread (reported dots read as the other\n"
          "size than the code has there), and thin (dots placed but too edge-on to report); None for other boards).");
    m.def("detect_arena_bytes", &detect_arena_bytes, py::arg("width"), py::arg("height"), py::arg("target"),
          "Arena bytes dc_detect needs for frames up to width x height with this target.");
}
