#include "convert.hpp"

#include <cmath>

namespace dotcal::convert {

namespace {

// Owned by the module that registered it, for the life of the interpreter.
PyObject *field_error_type = nullptr;

bool is_real(py::handle h)
{
    if (py::isinstance<py::bool_>(h))
        return false;
    if (py::isinstance<py::float_>(h) || py::isinstance<py::int_>(h))
        return true;
    // numpy scalars (float64, int32, ...) are numbers too; a 0-d array is not a field value
    return PyObject_HasAttrString(h.ptr(), "dtype") && !py::isinstance<py::array>(h) &&
           PyNumber_Check(h.ptr()) && !py::isinstance<py::str>(h);
}

std::string type_name(py::handle h) { return py::str(py::type::handle_of(h).attr("__name__")); }

} // namespace

void register_errors(py::module_ &m)
{
    const std::string name = py::cast<std::string>(m.attr("__name__")) + ".FieldError";
    py::tuple bases = py::make_tuple(py::handle(PyExc_ValueError), py::handle(PyExc_TypeError));
    field_error_type = PyErr_NewExceptionWithDoc(
        name.c_str(),
        "A missing or ill-typed field of a dict given to the native module (a ValueError naming the field).",
        bases.ptr(), nullptr);
    if (!field_error_type)
        throw py::error_already_set();
    m.attr("FieldError") = py::handle(field_error_type);
    py::register_local_exception_translator([](std::exception_ptr p) {
        try {
            if (p)
                std::rethrow_exception(p);
        } catch (const FieldError &e) {
            PyErr_SetString(field_error_type, e.what());
        }
    });
}

// ---- Fields ----------------------------------------------------------------

py::handle Fields::get(const char *key)
{
    used_.insert(key);
    if (!d_.contains(key))
        fail(std::string("missing key '") + key + "'");
    return d_[key];
}

long long Fields::integer(const char *key, long long lo, long long hi)
{
    py::handle h = get(key);
    if (py::isinstance<py::bool_>(h) || !py::isinstance<py::int_>(h))
        fail(std::string("'") + key + "' must be an int");
    long long v;
    try {
        v = py::cast<long long>(h);
    } catch (const py::cast_error &) {
        throw py::value_error(what_ + ": '" + key + "' is out of range");
    }
    if (v < lo || v > hi)
        throw py::value_error(what_ + ": '" + key + "' = " + std::to_string(v) + " is outside " + std::to_string(lo) +
                              ".." + std::to_string(hi));
    return v;
}

uint64_t Fields::u64(const char *key)
{
    py::handle h = get(key);
    if (py::isinstance<py::bool_>(h) || !py::isinstance<py::int_>(h))
        fail(std::string("'") + key + "' must be an int");
    try {
        return py::cast<uint64_t>(h);
    } catch (const py::cast_error &) {
        throw py::value_error(what_ + ": '" + key + "' must be 0..2^64-1");
    }
}

bool Fields::boolean(const char *key)
{
    py::handle h = get(key);
    if (!py::isinstance<py::bool_>(h))
        fail(std::string("'") + key + "' must be a bool");
    return py::cast<bool>(h);
}

std::string Fields::text(const char *key)
{
    py::handle h = get(key);
    if (!py::isinstance<py::str>(h))
        fail(std::string("'") + key + "' must be a str");
    return py::cast<std::string>(h);
}

std::string Fields::raw(const char *key)
{
    py::handle h = get(key);
    if (!py::isinstance<py::bytes>(h))
        fail(std::string("'") + key + "' must be bytes");
    return py::cast<std::string>(h);
}

double Fields::real(const char *key, bool finite)
{
    py::handle h = get(key);
    if (!is_real(h))
        fail(std::string("'") + key + "' must be a number, not " + type_name(h));
    const double v = py::cast<double>(h);
    if (finite && !std::isfinite(v))
        fail(std::string("'") + key + "' must be finite");
    return v;
}

long long Fields::whole(const char *key, long long lo, long long hi)
{
    const double v = real(key, true);
    if (v != std::floor(v) || v < double(lo) || v > double(hi))
        fail(std::string("'") + key + "' must be a whole number " + std::to_string(lo) + ".." + std::to_string(hi));
    return static_cast<long long>(v);
}

std::vector<double> Fields::reals(const char *key)
{
    py::handle h = get(key);
    const std::string bad = std::string("'") + key + "' must be a list of numbers";
    if (py::isinstance<py::str>(h) || py::isinstance<py::bytes>(h) || !py::isinstance<py::sequence>(h)) {
        if (!py::isinstance<py::array>(h))
            fail(bad);
    }
    std::vector<double> out;
    for (py::handle item : py::iter(h)) {
        if (!is_real(item))
            fail(bad);
        out.push_back(py::cast<double>(item));
    }
    return out;
}

std::vector<double> Fields::column(const char *key)
{
    py::handle h = get(key);
    if (py::isinstance<py::str>(h) || py::isinstance<py::bytes>(h))
        fail(std::string("'") + key + "' must be a one-dimensional array of numbers");
    Array a;
    try {
        a = py::cast<Array>(h);
    } catch (const py::cast_error &) {
        fail(std::string("'") + key + "' must be a one-dimensional array of numbers");
    }
    if (a.ndim() != 1)
        fail(std::string("'") + key + "' must be one-dimensional");
    return std::vector<double>(a.data(), a.data() + a.size());
}

int64_t Fields::to_fixed(double v, const std::string &key, int frac_bits, int int_bits) const
{
    const double limit = std::ldexp(1.0, int_bits);
    if (!std::isfinite(v) || v >= limit || v < -limit)
        throw py::value_error(what_ + ": '" + key + "' is not finite or out of range");
    return static_cast<int64_t>(std::llround(std::ldexp(v, frac_bits)));
}

void Fields::finish() const
{
    for (auto item : d_) {
        const std::string k = py::cast<std::string>(py::str(item.first));
        if (!used_.count(k))
            fail("unknown key '" + k + "'");
    }
}

// ---- camera -----------------------------------------------------------------

Camera camera(const py::handle &obj, const std::string &what)
{
    if (!py::isinstance<py::dict>(obj))
        throw FieldError(what + ": expected a dict, got " + type_name(obj));
    const py::dict d = py::reinterpret_borrow<py::dict>(obj);
    Fields f(d, what);
    Camera c;
    c.width = int(f.whole("width", 1, kCameraMaxSide));
    c.height = int(f.whole("height", 1, kCameraMaxSide));
    c.fx = f.real("fx", true);
    if (!(c.fx > 0))
        f.fail("'fx' must be positive");
    c.fy = f.real("fy", true);
    if (!(c.fy > 0))
        f.fail("'fy' must be positive");
    c.cx = f.real("cx", true);
    c.cy = f.real("cy", true);
    c.skew = f.given("skew") ? f.real("skew", true) : 0.0;
    if (f.given("dist"))
        c.dist = f.reals("dist");
    const size_t n = c.dist.size();
    if (n != 0 && n != 4 && n != 5 && n != 8)
        f.fail("'dist' must have 0, 4, 5 or 8 coefficients (k1 k2 p1 p2 [k3 [k4 k5 k6]]), got " + std::to_string(n));
    for (double k : c.dist)
        if (!std::isfinite(k))
            f.fail("'dist' coefficients must be finite");
    c.model = n == 8 ? "rational8" : "opencv5";
    if (f.given("model")) {
        const std::string model = f.text("model");
        if (model != "opencv5" && model != "rational8")
            f.fail("'model' must be 'opencv5' or 'rational8', not '" + model + "'");
        if (model != c.model)
            f.fail("model '" + model + "' takes " + (model == "rational8" ? "8" : "at most 5") +
                   " coefficients, 'dist' has " + std::to_string(n));
    }
    return c;
}

py::dict camera_dict(const Camera &c)
{
    using namespace py::literals;
    py::list dist;
    for (double k : c.dist)
        dist.append(k);
    return py::dict("width"_a = c.width, "height"_a = c.height, "fx"_a = c.fx, "fy"_a = c.fy, "cx"_a = c.cx,
                    "cy"_a = c.cy, "skew"_a = c.skew, "dist"_a = dist, "model"_a = c.model);
}

solver::Intrinsics intrinsics(const Camera &c)
{
    using namespace solver;
    Intrinsics k = Intrinsics::Zero();
    k[FX] = c.fx;
    k[FY] = c.fy;
    k[CX] = c.cx;
    k[CY] = c.cy;
    k[SKEW] = c.skew;
    for (size_t i = 0; i < c.dist.size(); i++)
        k[Eigen::Index(K1 + i)] = c.dist[i];
    return k;
}

// ---- target and arrays ----------------------------------------------------------

dc_target target(const std::string &spec)
{
    dc_target t;
    char err[DC_TARGET_ERR_MAX];
    if (dc_target_parse(spec.data(), spec.size(), &t, err, sizeof err) != 0)
        throw py::value_error("target '" + spec + "': " + err);
    return t;
}

Array rows(const py::handle &obj, const char *name, py::ssize_t cols)
{
    const std::string shape = std::string(name) + " must be an N x " + std::to_string(cols) + " array";
    Array a;
    try {
        a = py::cast<Array>(obj);
    } catch (const py::cast_error &) {
        throw FieldError(shape + " of numbers");
    }
    if (a.ndim() != 2 || a.shape(1) != cols)
        throw FieldError(shape);
    return a;
}

Eigen::Vector3d vec3(const py::handle &obj, const char *name)
{
    Array a;
    try {
        a = py::cast<Array>(obj);
    } catch (const py::cast_error &) {
        throw FieldError(std::string(name) + " must be 3 numbers");
    }
    if (a.size() != 3)
        throw FieldError(std::string(name) + " must be 3 numbers");
    const Eigen::Vector3d v(a.data()[0], a.data()[1], a.data()[2]);
    if (!v.allFinite())
        throw FieldError(std::string(name) + " must be 3 finite numbers");
    return v;
}

} // namespace dotcal::convert
