// Python bindings of the calibration record (common/calib): the camera's own
// C codec, so the host cannot drift from it. A record is a plain dict (keys:
// host/dotcal/protocol.py); every error is a ValueError naming what is wrong.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "codec_common.hpp"
#include "convert.hpp"

extern "C" {
#include "common/bytes.h"
#include "common/calib.h"
}

namespace py = pybind11;
using dotcal::convert::Fields;
using namespace dotcal::codec;

namespace {

const char *model_name(uint8_t m) { return m == DC_CALIB_MODEL_OPENCV5 ? "opencv5" : "rational8"; }

struct CalibInput {
    dc_calib c;
    std::vector<uint8_t> table;
};

void calib_from_dict(const py::dict &d, CalibInput &in)
{
    Fields f(d, "calibration record");
    dc_calib &c = in.c;
    std::memset(&c, 0, sizeof c);
    f.allow("crc"); // present in calib_decode's output; recomputed here
    c.sequence = static_cast<uint32_t>(f.integer("sequence", 0, UINT32_MAX));
    std::string serial = f.text("serial");
    if (serial.empty() || serial.size() > DC_CALIB_SERIAL_MAX || serial.find('\0') != std::string::npos)
        throw py::value_error("calibration record: 'serial' must be 1.." + std::to_string(DC_CALIB_SERIAL_MAX) +
                              " bytes of UTF-8");
    std::memcpy(c.serial, serial.data(), serial.size());
    c.width = static_cast<uint16_t>(f.integer("width", 0, UINT16_MAX));
    c.height = static_cast<uint16_t>(f.integer("height", 0, UINT16_MAX));
    std::string model = f.text("model");
    if (model == "opencv5")
        c.model = DC_CALIB_MODEL_OPENCV5;
    else if (model == "rational8")
        c.model = DC_CALIB_MODEL_RATIONAL8;
    else
        throw py::value_error("calibration record: 'model' must be 'opencv5' or 'rational8'");
    c.fx = f.fixed("fx", 32, 31);
    c.fy = f.fixed("fy", 32, 31);
    c.cx = f.fixed("cx", 32, 31);
    c.cy = f.fixed("cy", 32, 31);
    c.skew = f.fixed("skew", 32, 31);
    py::list dist = py::cast<py::list>(f.get("dist"));
    size_t want = c.model == DC_CALIB_MODEL_OPENCV5 ? 5 : 8;
    if (dist.size() != want)
        throw py::value_error("calibration record: 'dist' must have " + std::to_string(want) + " coefficients for " +
                              model);
    for (size_t i = 0; i < want; i++)
        c.dist[i] = f.to_fixed(py::cast<double>(dist[i]), "dist", 48, 15);

    py::handle pose = f.get("pose");
    if (!pose.is_none()) {
        py::dict pd = py::cast<py::dict>(pose);
        Fields p(pd, "calibration record pose");
        py::list r = py::cast<py::list>(p.get("rotation"));
        py::list t = py::cast<py::list>(p.get("translation_mm"));
        if (r.size() != 9 || t.size() != 3)
            throw py::value_error("calibration record pose: 'rotation' needs 9 numbers, 'translation_mm' 3");
        for (size_t i = 0; i < 9; i++) {
            int64_t v = p.to_fixed(py::cast<double>(r[i]), "rotation", 30, 1);
            c.rotation[i] = static_cast<dc_q30>(v > DC_Q30_ONE ? DC_Q30_ONE : (v < -DC_Q30_ONE ? -DC_Q30_ONE : v));
        }
        for (size_t i = 0; i < 3; i++)
            c.translation_mm[i] = p.to_fixed(py::cast<double>(t[i]), "translation_mm", 32, 31);
        p.finish();
        c.has_pose = 1;
    }
    py::handle table = f.get("table");
    if (!table.is_none()) {
        py::dict td = py::cast<py::dict>(table);
        Fields t(td, "calibration record table");
        c.table_step_px = static_cast<uint16_t>(t.integer("step_px", 1, UINT16_MAX));
        c.table_nodes_x = static_cast<uint16_t>(t.integer("nodes_x", 1, DC_CALIB_TABLE_MAX_SIDE));
        c.table_nodes_y = static_cast<uint16_t>(t.integer("nodes_y", 1, DC_CALIB_TABLE_MAX_SIDE));
        py::sequence offsets = py::cast<py::sequence>(t.get("offsets"));
        size_t nodes = static_cast<size_t>(c.table_nodes_x) * c.table_nodes_y;
        if (static_cast<size_t>(py::len(offsets)) != nodes)
            throw py::value_error("calibration record table: 'offsets' needs nodes_x * nodes_y = " +
                                  std::to_string(nodes) + " (du, dv) pairs");
        in.table.resize(nodes * 8);
        for (size_t i = 0; i < nodes; i++) {
            py::sequence pair = py::cast<py::sequence>(offsets[i]);
            if (py::len(pair) != 2)
                throw py::value_error("calibration record table: each offset is a (du, dv) pair");
            for (size_t k = 0; k < 2; k++) {
                int64_t v = t.to_fixed(py::cast<double>(pair[k]), "offsets", 16, 15);
                dc_put_u32le(in.table.data() + 8 * i + 4 * k, static_cast<uint32_t>(v));
            }
        }
        t.finish();
        c.has_table = 1;
        c.table_data = in.table.data();
    }
    f.finish();
}

py::dict calib_to_dict(const dc_calib &c, uint32_t crc)
{
    py::dict d;
    d["sequence"] = c.sequence;
    d["serial"] = py::str(c.serial);
    d["width"] = c.width;
    d["height"] = c.height;
    d["model"] = model_name(c.model);
    d["fx"] = q32_to_double(c.fx);
    d["fy"] = q32_to_double(c.fy);
    d["cx"] = q32_to_double(c.cx);
    d["cy"] = q32_to_double(c.cy);
    d["skew"] = q32_to_double(c.skew);
    py::list dist;
    for (int i = 0; i < (c.model == DC_CALIB_MODEL_OPENCV5 ? 5 : 8); i++)
        dist.append(q48_to_double(c.dist[i]));
    d["dist"] = dist;
    if (c.has_pose) {
        py::dict p;
        py::list r, t;
        for (int i = 0; i < 9; i++)
            r.append(q30_to_double(c.rotation[i]));
        for (int i = 0; i < 3; i++)
            t.append(q32_to_double(c.translation_mm[i]));
        p["rotation"] = r;
        p["translation_mm"] = t;
        d["pose"] = p;
    } else {
        d["pose"] = py::none();
    }
    if (c.has_table) {
        py::dict t;
        t["step_px"] = c.table_step_px;
        t["nodes_x"] = c.table_nodes_x;
        t["nodes_y"] = c.table_nodes_y;
        py::list offsets;
        for (uint32_t iy = 0; iy < c.table_nodes_y; iy++)
            for (uint32_t ix = 0; ix < c.table_nodes_x; ix++) {
                dc_q16 du, dv;
                dc_calib_table_node(&c, ix, iy, &du, &dv);
                offsets.append(py::make_tuple(q16_to_double(du), q16_to_double(dv)));
            }
        t["offsets"] = offsets;
        d["table"] = t;
    } else {
        d["table"] = py::none();
    }
    d["crc"] = crc;
    return d;
}

py::bytes calib_encode(const py::dict &d)
{
    CalibInput in;
    calib_from_dict(d, in);
    size_t size = dc_calib_encoded_size(&in.c);
    if (size > DC_CALIB_MAX_SIZE)
        throw_calib(in.c.has_table ? DC_CALIB_E_TABLE : DC_CALIB_E_LENGTH);
    std::vector<uint8_t> out(size);
    size_t n = 0;
    dc_calib_status s = dc_calib_encode(&in.c, out.data(), out.size(), &n);
    if (s != DC_CALIB_OK)
        throw_calib(s);
    return py::bytes(reinterpret_cast<const char *>(out.data()), n);
}

py::dict calib_decode(const py::bytes &b)
{
    std::string rec = bytes_view(b);
    dc_calib c;
    const uint8_t *p = reinterpret_cast<const uint8_t *>(rec.data());
    dc_calib_status s = dc_calib_decode(p, rec.size(), &c);
    if (s != DC_CALIB_OK)
        throw_calib(s);
    return calib_to_dict(c, dc_calib_stored_crc(p, rec.size()));
}

} // namespace

void dotcal::bind_record(py::module_ &m)
{
    m.attr("CALIB_VERSION") = DC_CALIB_VERSION;
    m.attr("CALIB_MAX_SIZE") = DC_CALIB_MAX_SIZE;
    m.def("calib_encode", &calib_encode, py::arg("calib"), "Calibration record bytes from a dict; validated.");
    m.def("calib_decode", &calib_decode, py::arg("record"), "Dict of a validated calibration record.");
    m.def(
        "calib_validate",
        [](const py::bytes &b) {
            std::string s = b;
            dc_calib_status st = dc_calib_validate(reinterpret_cast<const uint8_t *>(s.data()), s.size());
            if (st != DC_CALIB_OK)
                throw_calib(st);
        },
        py::arg("record"), "Raise ValueError naming the problem unless record is a valid calibration record.");
}
