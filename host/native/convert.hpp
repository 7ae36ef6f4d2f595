// Conversions from Python values that every binding shares: dict fields,
// the camera dict, the target spec and numeric arrays. One rule throughout:
// a missing or ill-typed field is a FieldError naming it, which Python sees
// as dotcal._native.FieldError, a ValueError (and, for callers that test for
// the type of a wrong value, a TypeError too).
#pragma once

#include <Eigen/Core>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "solver/camera_model.hpp"

extern "C" {
#include "common/target.h"
}

namespace dotcal::convert {

namespace py = pybind11;

using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

struct FieldError : std::invalid_argument {
    using std::invalid_argument::invalid_argument;
};

// Adds FieldError to the module and translates the C++ exception into it.
void register_errors(py::module_ &m);

// Reads the fields of one dict; `what` starts every message ("camera",
// "HELLO", "view 3"). finish() rejects the keys nobody asked for.
class Fields {
  public:
    Fields(const py::dict &d, std::string what) : d_(d), what_(std::move(what)) {}

    py::handle get(const char *key);
    bool has(const char *key) const { return d_.contains(key); }
    // Present and not None.
    bool given(const char *key) const { return d_.contains(key) && !d_[key].is_none(); }
    void allow(const char *key) { used_.insert(key); }

    long long integer(const char *key, long long lo, long long hi);
    uint64_t u64(const char *key);
    bool boolean(const char *key);
    std::string text(const char *key);
    std::string raw(const char *key);
    // An int or a float (not a bool); finite when asked.
    double real(const char *key, bool finite = false);
    // A real number that holds a whole value in lo..hi (2.0 counts, 2.5 does not).
    long long whole(const char *key, long long lo, long long hi);
    // A list (or 1-D array) of real numbers.
    std::vector<double> reals(const char *key);
    // A 1-D float array of any length.
    std::vector<double> column(const char *key);
    // A real number as a fixed-point integer with frac_bits fraction bits,
    // rounded to nearest; |value| must be below 2^int_bits.
    int64_t fixed(const char *key, int frac_bits, int int_bits) { return to_fixed(real(key), key, frac_bits, int_bits); }
    int64_t to_fixed(double v, const std::string &key, int frac_bits, int int_bits) const;

    void finish() const;
    const std::string &what() const { return what_; }
    [[noreturn]] void fail(const std::string &message) const { throw FieldError(what_ + ": " + message); }

  private:
    const py::dict &d_;
    std::string what_;
    std::set<std::string> used_;
};

// The camera dict of every binding: width, height, fx, fy, cx, cy required;
// skew (0), dist (none) and model (from dist) optional; other keys ignored.
struct Camera {
    int width = 0, height = 0;
    double fx = 0, fy = 0, cx = 0, cy = 0, skew = 0;
    std::vector<double> dist; // 0, 4, 5 or 8 coefficients as given
    std::string model;        // "opencv5" or "rational8"
};

inline constexpr int kCameraMaxSide = 16384;

Camera camera(const py::handle &obj, const std::string &what = "camera");
// The normalised dict Python's dotcal.camera.Camera is built from.
py::dict camera_dict(const Camera &c);
// The solver's intrinsic vector (coefficients past dist are 0).
solver::Intrinsics intrinsics(const Camera &c);

// A target spec; ValueError "target 'SPEC': cause".
dc_target target(const std::string &spec);

// An N x cols float array.
Array rows(const py::handle &obj, const char *name, py::ssize_t cols);
// Three finite numbers.
Eigen::Vector3d vec3(const py::handle &obj, const char *name);

} // namespace dotcal::convert
