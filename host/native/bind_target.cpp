// Target spec parsing for Python, through common/target.c.
#include <stdexcept>
#include <string>

#include "bindings.hpp"
#include "convert.hpp"

extern "C" {
#include "common/target.h"
}

namespace py = pybind11;

namespace {

dc_target parse_or_throw(const std::string &spec) { return dotcal::convert::target(spec); }

// make(t, row, col, x_mm, y_mm) of every dot of the board, row-major.
template <typename Make> py::list each_dot(const std::string &spec, Make make)
{
    const dc_target t = parse_or_throw(spec);
    py::list out;
    for (int r = 0; r < t.rows; r++)
        for (int c = 0; c < t.cols; c++) {
            int32_t x, y;
            dc_target_object_point(&t, r, c, &x, &y);
            out.append(make(t, r, c, x / 1000.0, y / 1000.0));
        }
    return out;
}

py::dict target_to_dict(const dc_target &t)
{
    char canonical[DC_TARGET_SPEC_MAX + 1];
    dc_target_format(&t, canonical, sizeof canonical);
    py::dict d;
    d["kind"] = t.kind == DC_GRID_ASYMMETRIC ? "adots" : "dots";
    d["cols"] = t.cols;
    d["rows"] = t.rows;
    d["pitch_mm"] = t.pitch_um / 1000.0;
    d["diameter_mm"] = t.diameter_um ? py::object(py::float_(t.diameter_um / 1000.0)) : py::object(py::none());
    d["marker"] = bool(t.has_marker);
    d["coded"] = bool(t.coded);
    d["spec"] = std::string(canonical);
    return d;
}

} // namespace

void dotcal::bind_target(py::module_ &m)
{
    m.def(
        "parse_target", [](const std::string &spec) { return target_to_dict(parse_or_throw(spec)); },
        py::arg("spec"),
        "Parse a target spec string; returns a dict (kind, cols, rows, pitch_mm, diameter_mm, marker, "
        "spec). Raises ValueError naming the bad part.");
    m.def(
        "target_object_points",
        [](const std::string &spec) {
            return each_dot(spec, [](const dc_target &, int r, int c, double x_mm, double y_mm) {
                return py::make_tuple(r, c, x_mm, y_mm);
            });
        },
        py::arg("spec"), "List of (row, col, x_mm, y_mm) for every dot of the board, row-major.");
    m.def(
        "target_dots",
        [](const std::string &spec) {
            return each_dot(spec, [](const dc_target &t, int r, int c, double x_mm, double y_mm) {
                py::dict d;
                d["row"] = r;
                d["col"] = c;
                d["x_mm"] = x_mm;
                d["y_mm"] = y_mm;
                int32_t dia = dc_target_dot_diameter_um(&t, r, c);
                d["diameter_mm"] = dia ? py::object(py::float_(dia / 1000.0)) : py::object(py::none());
                d["big"] = dc_target_dot_is_big(&t, r, c) != 0;
                return d;
            });
        },
        py::arg("spec"),
        "Every dot of the board, row-major: dicts with row, col, x_mm, y_mm, diameter_mm (None when the spec "
        "gives no diameter) and big (a coded board's big dots, coded v1).");
}
