// Python bindings of the wire protocol and the calibration record
// (common/crc32c, cobs, frame, wire, calib): the camera's own C codec, so the
// host cannot drift from it. Messages are plain dicts; the keys of each
// type are listed in host/dotcal/protocol.py. Every error is a ValueError
// (TypeError for a value of the wrong Python type) naming what is wrong.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "bindings.hpp"

extern "C" {
#include "common/bytes.h"
#include "common/calib.h"
#include "common/cobs.h"
#include "common/crc32c.h"
#include "common/frame.h"
#include "common/wire.h"
#include "firmware/vision/detect.h"
}

namespace py = pybind11;

// The wire carries the detector's status numbers unchanged (the reasons are
// checked by tests/c/common/test_wire.c, so a new reason fails a test, not the build).
static_assert(DC_WIRE_STATUS_MAX == DC_DETECT_NOT_FOUND, "DOTS status range out of step with detect.h");

namespace {

const char *wire_error_name(dc_wire_status s)
{
    switch (s) {
    case DC_WIRE_OK: return "ok";
    case DC_WIRE_E_ARG: return "arg";
    case DC_WIRE_E_TYPE: return "type";
    case DC_WIRE_E_SPACE: return "space";
    case DC_WIRE_E_SHORT: return "short";
    case DC_WIRE_E_TRAILING: return "trailing";
    case DC_WIRE_E_STRING: return "string";
    case DC_WIRE_E_RANGE: return "range";
    case DC_WIRE_E_RESERVED: return "reserved";
    case DC_WIRE_E_TARGET: return "target";
    case DC_WIRE_E_COUNT: return "count";
    case DC_WIRE_E_CALIB: return "calib";
    }
    return "unknown";
}

const char *calib_error_name(dc_calib_status s)
{
    switch (s) {
    case DC_CALIB_OK: return "ok";
    case DC_CALIB_E_ARG: return "arg";
    case DC_CALIB_E_SPACE: return "space";
    case DC_CALIB_E_SHORT: return "short";
    case DC_CALIB_E_MAGIC: return "magic";
    case DC_CALIB_E_VERSION: return "version";
    case DC_CALIB_E_LENGTH: return "length";
    case DC_CALIB_E_CRC: return "crc";
    case DC_CALIB_E_RESERVED: return "reserved";
    case DC_CALIB_E_SERIAL: return "serial";
    case DC_CALIB_E_IMAGE_SIZE: return "image_size";
    case DC_CALIB_E_MODEL: return "model";
    case DC_CALIB_E_FOCAL: return "focal";
    case DC_CALIB_E_PRINCIPAL: return "principal";
    case DC_CALIB_E_SKEW: return "skew";
    case DC_CALIB_E_DIST: return "dist";
    case DC_CALIB_E_SECTION: return "section";
    case DC_CALIB_E_POSE: return "pose";
    case DC_CALIB_E_TABLE: return "table";
    }
    return "unknown";
}

[[noreturn]] void throw_calib(dc_calib_status s)
{
    throw py::value_error(std::string("calibration record: ") + calib_error_name(s) + ": " +
                          dc_calib_status_text(s));
}

std::string type_label(uint8_t type)
{
    const char *name = dc_wire_type_name(type);
    return name ? name : "type " + std::to_string(type);
}

[[noreturn]] void throw_wire(uint8_t type, dc_wire_status s, dc_calib_status calib = DC_CALIB_OK)
{
    std::string msg = type_label(type) + ": " + wire_error_name(s) + ": " + dc_wire_status_text(s);
    if (s == DC_WIRE_E_CALIB)
        msg += std::string(" (") + calib_error_name(calib) + ": " + dc_calib_status_text(calib) + ")";
    throw py::value_error(msg);
}

uint8_t type_from_object(const py::object &t)
{
    if (py::isinstance<py::str>(t)) {
        std::string name = py::cast<std::string>(t);
        for (int i = DC_MSG_TYPE_FIRST; i <= DC_MSG_TYPE_LAST; i++)
            if (name == dc_wire_type_name(static_cast<uint8_t>(i)))
                return static_cast<uint8_t>(i);
        throw py::value_error("unknown message type '" + name + "'");
    }
    long long v = py::cast<long long>(t);
    if (v < 0 || v > 255)
        throw py::value_error("message type must be 0..255");
    return static_cast<uint8_t>(v);
}

std::string bytes_view(const py::bytes &b) { return std::string(b); }

// Reads a message dict: every key must be known, every needed key present.
class Fields {
  public:
    Fields(const py::dict &d, std::string what) : d_(d), what_(std::move(what)) {}

    py::handle get(const char *key)
    {
        used_.insert(key);
        if (!d_.contains(key))
            throw py::value_error(what_ + ": missing key '" + key + "'");
        return d_[key];
    }
    bool has(const char *key) const { return d_.contains(key); }
    void allow(const char *key) { used_.insert(key); }

    long long integer(const char *key, long long lo, long long hi)
    {
        py::handle h = get(key);
        if (py::isinstance<py::bool_>(h) || !py::isinstance<py::int_>(h))
            throw py::type_error(what_ + ": '" + key + "' must be an int");
        long long v;
        try {
            v = py::cast<long long>(h);
        } catch (const py::cast_error &) {
            throw py::value_error(what_ + ": '" + key + "' is out of range");
        }
        if (v < lo || v > hi)
            throw py::value_error(what_ + ": '" + key + "' = " + std::to_string(v) + " is outside " +
                                  std::to_string(lo) + ".." + std::to_string(hi));
        return v;
    }
    uint64_t u64(const char *key)
    {
        py::handle h = get(key);
        if (py::isinstance<py::bool_>(h) || !py::isinstance<py::int_>(h))
            throw py::type_error(what_ + ": '" + key + "' must be an int");
        try {
            return py::cast<uint64_t>(h);
        } catch (const py::cast_error &) {
            throw py::value_error(what_ + ": '" + key + "' must be 0..2^64-1");
        }
    }
    bool boolean(const char *key)
    {
        py::handle h = get(key);
        if (!py::isinstance<py::bool_>(h))
            throw py::type_error(what_ + ": '" + key + "' must be a bool");
        return py::cast<bool>(h);
    }
    std::string text(const char *key)
    {
        py::handle h = get(key);
        if (!py::isinstance<py::str>(h))
            throw py::type_error(what_ + ": '" + key + "' must be a str");
        return py::cast<std::string>(h);
    }
    std::string raw(const char *key)
    {
        py::handle h = get(key);
        if (!py::isinstance<py::bytes>(h))
            throw py::type_error(what_ + ": '" + key + "' must be bytes");
        return py::cast<std::string>(h);
    }
    double real(const char *key)
    {
        py::handle h = get(key);
        if (py::isinstance<py::bool_>(h) || !(py::isinstance<py::float_>(h) || py::isinstance<py::int_>(h)))
            throw py::type_error(what_ + ": '" + key + "' must be a number");
        return py::cast<double>(h);
    }
    // A real number as a fixed-point integer with frac_bits fraction bits,
    // rounded to nearest; |value| must be below 2^int_bits.
    int64_t fixed(const char *key, int frac_bits, int int_bits) { return to_fixed(real(key), key, frac_bits, int_bits); }

    int64_t to_fixed(double v, const std::string &key, int frac_bits, int int_bits) const
    {
        double limit = std::ldexp(1.0, int_bits);
        if (!std::isfinite(v) || v >= limit || v < -limit)
            throw py::value_error(what_ + ": '" + key + "' is not finite or out of range");
        return static_cast<int64_t>(std::llround(std::ldexp(v, frac_bits)));
    }

    void finish() const
    {
        for (auto item : d_) {
            std::string k = py::cast<std::string>(py::str(item.first));
            if (!used_.count(k))
                throw py::value_error(what_ + ": unknown key '" + k + "'");
        }
    }
    const std::string &what() const { return what_; }

  private:
    const py::dict &d_;
    std::string what_;
    std::set<std::string> used_;
};

double q16_to_double(int32_t v) { return static_cast<double>(v) / 65536.0; }
double q32_to_double(int64_t v) { return std::ldexp(static_cast<double>(v), -32); }
double q48_to_double(int64_t v) { return std::ldexp(static_cast<double>(v), -48); }
double q30_to_double(int32_t v) { return std::ldexp(static_cast<double>(v), -30); }

void set_name(dc_wire_name *dst, Fields &f, const char *key)
{
    std::string s = f.text(key);
    if (s.size() > DC_WIRE_NAME_MAX || dc_wire_name_set(dst, s.c_str()) != DC_WIRE_OK || std::strlen(dst->text) != s.size())
        throw py::value_error(f.what() + ": '" + key + "' must be UTF-8 without NUL, at most " +
                              std::to_string(DC_WIRE_NAME_MAX) + " bytes");
}

void set_text(dc_wire_text *dst, Fields &f, const char *key)
{
    std::string s = f.text(key);
    if (s.size() > DC_WIRE_TEXT_MAX || dc_wire_text_set(dst, s.c_str()) != DC_WIRE_OK || std::strlen(dst->text) != s.size())
        throw py::value_error(f.what() + ": '" + key + "' must be UTF-8 without NUL, at most " +
                              std::to_string(DC_WIRE_TEXT_MAX) + " bytes");
}

py::str str_of(const char *text, size_t len) { return py::str(text, len); }

// ---- calibration record -------------------------------------------------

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

// ---- messages ----------------------------------------------------------

const char *const kModes[] = {"free_run", "trigger", "single"};

const char *const kLinkKeys[] = {"frames",    "cobs_errors", "crc_errors", "oversize",
                                 "too_short", "bad_version", "bad_length"};

uint32_t *link_fields(dc_frame_stats &s, int i)
{
    uint32_t *v[] = {&s.frames, &s.cobs_errors, &s.crc_errors, &s.oversize, &s.too_short, &s.bad_version, &s.bad_length};
    return v[i];
}

py::dict link_to_dict(dc_frame_stats s)
{
    py::dict d;
    for (int i = 0; i < 7; i++)
        d[kLinkKeys[i]] = *link_fields(s, i);
    return d;
}

struct MessageInput {
    dc_msg m;
    std::vector<dc_wire_dot> dots;
    std::string record;
};

void dots_from_dict(Fields &f, dc_msg_dots &m, std::vector<dc_wire_dot> &dots)
{
    m.frame_id = static_cast<uint32_t>(f.integer("frame_id", 0, UINT32_MAX));
    m.timestamp_us = f.u64("timestamp_us");
    m.status = static_cast<uint8_t>(f.integer("status", 0, 255));
    m.reason = static_cast<uint8_t>(f.integer("reason", 0, 255));
    bool measured = f.boolean("measured");
    m.flags = measured ? DC_DOTS_FLAG_MEASURED : 0;
    m.detect_time_us = static_cast<uint32_t>(f.integer("detect_time_us", 0, UINT32_MAX));
    m.width = static_cast<uint16_t>(f.integer("width", 0, UINT16_MAX));
    m.height = static_cast<uint16_t>(f.integer("height", 0, UINT16_MAX));
    m.candidate_count = static_cast<uint16_t>(f.integer("candidate_count", 0, UINT16_MAX));
    py::list list = py::cast<py::list>(f.get("dots"));
    if (list.size() > DC_TARGET_MAX_DOTS)
        throw_wire(DC_MSG_DOTS, DC_WIRE_E_COUNT);
    dots.resize(list.size());
    for (size_t i = 0; i < list.size(); i++) {
        py::dict dd = py::cast<py::dict>(list[i]);
        Fields g(dd, "DOTS dot " + std::to_string(i));
        dc_wire_dot &d = dots[i];
        std::memset(&d, 0, sizeof d);
        d.row = static_cast<int16_t>(g.integer("row", INT16_MIN, INT16_MAX));
        d.col = static_cast<int16_t>(g.integer("col", INT16_MIN, INT16_MAX));
        d.u = static_cast<dc_q16>(g.fixed("u", 16, 15));
        d.v = static_cast<dc_q16>(g.fixed("v", 16, 15));
        d.major = static_cast<dc_q16>(g.fixed("major", 16, 15));
        d.minor = static_cast<dc_q16>(g.fixed("minor", 16, 15));
        d.angle_deg = static_cast<dc_q16>(g.fixed("angle_deg", 16, 15));
        d.residual = static_cast<dc_q16>(g.fixed("residual", 16, 15));
        d.contrast = static_cast<uint16_t>(g.integer("contrast", 0, UINT16_MAX));
        d.edge_points = static_cast<uint16_t>(g.integer("edge_points", 0, UINT16_MAX));
        if (measured) {
            d.x_mm = static_cast<dc_q16>(g.fixed("x_mm", 16, 15));
            d.y_mm = static_cast<dc_q16>(g.fixed("y_mm", 16, 15));
            d.radius_mm = static_cast<dc_q16>(g.fixed("radius_mm", 16, 15));
        }
        g.finish();
    }
    m.dot_count = static_cast<uint16_t>(dots.size());
    m.dots = dots.data();
    m.dots_cap = static_cast<uint32_t>(dots.size());
}

void message_from_dict(uint8_t type, const py::dict &d, MessageInput &in)
{
    dc_msg &m = in.m;
    std::memset(&m, 0, sizeof m);
    m.type = type;
    Fields f(d, type_label(type));
    switch (type) {
    case DC_MSG_HELLO: set_name(&m.u.hello.host_version, f, "host_version"); break;
    case DC_MSG_INFO: {
        dc_msg_info &i = m.u.info;
        set_name(&i.serial, f, "serial");
        set_name(&i.firmware_version, f, "firmware_version");
        i.protocol_version = static_cast<uint8_t>(f.integer("protocol_version", 0, 255));
        set_name(&i.board, f, "board");
        set_name(&i.sensor, f, "sensor");
        i.width = static_cast<uint16_t>(f.integer("width", 0, UINT16_MAX));
        i.height = static_cast<uint16_t>(f.integer("height", 0, UINT16_MAX));
        i.calib_present = f.boolean("calib_present") ? 1 : 0;
        i.calib_sequence = static_cast<uint32_t>(f.integer("calib_sequence", 0, UINT32_MAX));
        i.calib_crc = static_cast<uint32_t>(f.integer("calib_crc", 0, UINT32_MAX));
        i.max_rate_mfps = static_cast<uint32_t>(f.integer("max_rate_mfps", 0, UINT32_MAX));
        i.capabilities = static_cast<uint32_t>(f.integer("capabilities", 0, UINT32_MAX));
        break;
    }
    case DC_MSG_SET_TARGET: {
        std::string spec = f.text("spec");
        if (spec.size() > DC_TARGET_SPEC_MAX)
            throw_wire(type, DC_WIRE_E_STRING);
        std::memcpy(m.u.set_target.spec, spec.data(), spec.size());
        m.u.set_target.spec[spec.size()] = '\0';
        m.u.set_target.spec_len = static_cast<uint8_t>(spec.size());
        break;
    }
    case DC_MSG_START_STREAM: {
        std::string mode = f.text("mode");
        int found = -1;
        for (int i = 0; i < 3; i++)
            if (mode == kModes[i])
                found = i;
        if (found < 0)
            throw py::value_error("START_STREAM: 'mode' must be 'free_run', 'trigger' or 'single'");
        m.u.start_stream.mode = static_cast<uint8_t>(found);
        m.u.start_stream.flags = static_cast<uint8_t>((f.boolean("measure") ? DC_STREAM_FLAG_MEASURE : 0) |
                                                      (f.boolean("partial") ? DC_STREAM_FLAG_PARTIAL : 0));
        m.u.start_stream.max_rate_mfps = static_cast<uint32_t>(f.integer("max_rate_mfps", 0, UINT32_MAX));
        break;
    }
    case DC_MSG_STOP_STREAM:
    case DC_MSG_CAPTURE:
    case DC_MSG_READ_CALIB:
    case DC_MSG_GET_STATS: break;
    case DC_MSG_DOTS: dots_from_dict(f, m.u.dots, in.dots); break;
    case DC_MSG_WRITE_CALIB:
    case DC_MSG_CALIB: {
        in.record = f.raw("record");
        m.u.calib.record = reinterpret_cast<const uint8_t *>(in.record.data());
        m.u.calib.record_len = static_cast<uint32_t>(in.record.size());
        if (type == DC_MSG_WRITE_CALIB) {
            std::string tag = f.raw("auth_tag");
            if (tag.size() > DC_WIRE_AUTH_TAG_MAX)
                throw_wire(type, DC_WIRE_E_RANGE);
            m.u.calib.auth_tag_len = static_cast<uint8_t>(tag.size());
            std::memcpy(m.u.calib.auth_tag, tag.data(), tag.size());
        } else {
            m.u.calib.slot = static_cast<uint8_t>(f.integer("slot", 0, 255));
        }
        break;
    }
    case DC_MSG_PROVISION_KEY: {
        std::string key = f.raw("key"), tag = f.raw("auth_tag");
        if (key.size() > DC_WIRE_KEY_MAX || tag.size() > DC_WIRE_AUTH_TAG_MAX)
            throw_wire(type, DC_WIRE_E_RANGE);
        m.u.provision_key.key_len = static_cast<uint8_t>(key.size());
        std::memcpy(m.u.provision_key.key, key.data(), key.size());
        m.u.provision_key.auth_tag_len = static_cast<uint8_t>(tag.size());
        std::memcpy(m.u.provision_key.auth_tag, tag.data(), tag.size());
        break;
    }
    case DC_MSG_ACK:
        m.u.ack.acked_type = static_cast<uint8_t>(f.integer("acked_type", 0, 255));
        m.u.ack.acked_seq = static_cast<uint16_t>(f.integer("acked_seq", 0, UINT16_MAX));
        m.u.ack.value = static_cast<uint32_t>(f.integer("value", 0, UINT32_MAX));
        break;
    case DC_MSG_NAK:
        m.u.nak.acked_type = static_cast<uint8_t>(f.integer("acked_type", 0, 255));
        m.u.nak.acked_seq = static_cast<uint16_t>(f.integer("acked_seq", 0, UINT16_MAX));
        m.u.nak.code = static_cast<uint16_t>(f.integer("code", 0, UINT16_MAX));
        set_text(&m.u.nak.text, f, "text");
        break;
    case DC_MSG_LOG:
        m.u.log.level = static_cast<uint8_t>(f.integer("level", 0, 255));
        m.u.log.uptime_ms = f.u64("uptime_ms");
        set_text(&m.u.log.text, f, "text");
        break;
    case DC_MSG_STATS: {
        dc_msg_stats &s = m.u.stats;
        s.frames = static_cast<uint32_t>(f.integer("frames", 0, UINT32_MAX));
        s.dropped = static_cast<uint32_t>(f.integer("dropped", 0, UINT32_MAX));
        s.detect_mean_us = static_cast<uint32_t>(f.integer("detect_mean_us", 0, UINT32_MAX));
        s.detect_max_us = static_cast<uint32_t>(f.integer("detect_max_us", 0, UINT32_MAX));
        s.rate_mfps = static_cast<uint32_t>(f.integer("rate_mfps", 0, UINT32_MAX));
        s.uptime_ms = f.u64("uptime_ms");
        py::dict link = py::cast<py::dict>(f.get("link"));
        Fields l(link, "STATS link");
        for (int i = 0; i < 7; i++)
            *link_fields(s.link, i) = static_cast<uint32_t>(l.integer(kLinkKeys[i], 0, UINT32_MAX));
        l.finish();
        break;
    }
    default: throw_wire(type, DC_WIRE_E_TYPE);
    }
    f.finish();
}

py::bytes encode_message(const py::object &type_obj, const py::dict &d)
{
    uint8_t type = type_from_object(type_obj);
    MessageInput in;
    message_from_dict(type, d, in);
    size_t cap = dc_wire_max_payload(type);
    std::vector<uint8_t> out(cap > 0 ? cap : 1);
    size_t n = 0;
    dc_wire_status s = dc_wire_encode(&in.m, out.data(), cap, &n);
    if (s != DC_WIRE_OK)
        throw_wire(type, s);
    return py::bytes(reinterpret_cast<const char *>(out.data()), n);
}

py::dict dots_to_dict(const dc_msg_dots &m)
{
    py::dict d;
    d["frame_id"] = m.frame_id;
    d["timestamp_us"] = m.timestamp_us;
    d["status"] = m.status;
    d["reason"] = m.reason;
    bool measured = m.flags & DC_DOTS_FLAG_MEASURED;
    d["measured"] = measured;
    d["detect_time_us"] = m.detect_time_us;
    d["width"] = m.width;
    d["height"] = m.height;
    d["candidate_count"] = m.candidate_count;
    py::list dots;
    for (uint32_t i = 0; i < m.dot_count; i++) {
        const dc_wire_dot &w = m.dots[i];
        py::dict e;
        e["row"] = w.row;
        e["col"] = w.col;
        e["u"] = q16_to_double(w.u);
        e["v"] = q16_to_double(w.v);
        e["major"] = q16_to_double(w.major);
        e["minor"] = q16_to_double(w.minor);
        e["angle_deg"] = q16_to_double(w.angle_deg);
        e["residual"] = q16_to_double(w.residual);
        e["contrast"] = w.contrast;
        e["edge_points"] = w.edge_points;
        if (measured) {
            e["x_mm"] = q16_to_double(w.x_mm);
            e["y_mm"] = q16_to_double(w.y_mm);
            e["radius_mm"] = q16_to_double(w.radius_mm);
        }
        dots.append(e);
    }
    d["dots"] = dots;
    return d;
}

py::dict decode_message(const py::object &type_obj, const py::bytes &payload)
{
    uint8_t type = type_from_object(type_obj);
    std::string bytes = bytes_view(payload);
    static thread_local std::vector<dc_wire_dot> dots(DC_TARGET_MAX_DOTS);
    dc_msg m;
    std::memset(&m, 0, sizeof m);
    m.u.dots.dots = dots.data();
    m.u.dots.dots_cap = DC_TARGET_MAX_DOTS;
    const uint8_t *p = reinterpret_cast<const uint8_t *>(bytes.data());
    dc_wire_status s = dc_wire_decode(type, p, bytes.size(), &m);
    if (s != DC_WIRE_OK)
        throw_wire(type, s, m.calib_status);
    py::dict d;
    switch (type) {
    case DC_MSG_HELLO: d["host_version"] = str_of(m.u.hello.host_version.text, m.u.hello.host_version.len); break;
    case DC_MSG_INFO: {
        const dc_msg_info &i = m.u.info;
        d["serial"] = str_of(i.serial.text, i.serial.len);
        d["firmware_version"] = str_of(i.firmware_version.text, i.firmware_version.len);
        d["protocol_version"] = i.protocol_version;
        d["board"] = str_of(i.board.text, i.board.len);
        d["sensor"] = str_of(i.sensor.text, i.sensor.len);
        d["width"] = i.width;
        d["height"] = i.height;
        d["calib_present"] = bool(i.calib_present);
        d["calib_sequence"] = i.calib_sequence;
        d["calib_crc"] = i.calib_crc;
        d["max_rate_mfps"] = i.max_rate_mfps;
        d["capabilities"] = i.capabilities;
        break;
    }
    case DC_MSG_SET_TARGET: d["spec"] = str_of(m.u.set_target.spec, m.u.set_target.spec_len); break;
    case DC_MSG_START_STREAM:
        d["mode"] = kModes[m.u.start_stream.mode];
        d["measure"] = bool(m.u.start_stream.flags & DC_STREAM_FLAG_MEASURE);
        d["partial"] = bool(m.u.start_stream.flags & DC_STREAM_FLAG_PARTIAL);
        d["max_rate_mfps"] = m.u.start_stream.max_rate_mfps;
        break;
    case DC_MSG_DOTS: d = dots_to_dict(m.u.dots); break;
    case DC_MSG_WRITE_CALIB:
    case DC_MSG_CALIB:
        d["record"] = py::bytes(reinterpret_cast<const char *>(m.u.calib.record), m.u.calib.record_len);
        if (type == DC_MSG_WRITE_CALIB)
            d["auth_tag"] = py::bytes(reinterpret_cast<const char *>(m.u.calib.auth_tag), m.u.calib.auth_tag_len);
        else
            d["slot"] = m.u.calib.slot;
        break;
    case DC_MSG_PROVISION_KEY: {
        const dc_msg_provision_key &k = m.u.provision_key;
        d["key"] = py::bytes(reinterpret_cast<const char *>(k.key), k.key_len);
        d["auth_tag"] = py::bytes(reinterpret_cast<const char *>(k.auth_tag), k.auth_tag_len);
        break;
    }
    case DC_MSG_ACK:
        d["acked_type"] = m.u.ack.acked_type;
        d["acked_seq"] = m.u.ack.acked_seq;
        d["value"] = m.u.ack.value;
        break;
    case DC_MSG_NAK:
        d["acked_type"] = m.u.nak.acked_type;
        d["acked_seq"] = m.u.nak.acked_seq;
        d["code"] = m.u.nak.code;
        d["text"] = str_of(m.u.nak.text.text, m.u.nak.text.len);
        break;
    case DC_MSG_LOG:
        d["level"] = m.u.log.level;
        d["uptime_ms"] = m.u.log.uptime_ms;
        d["text"] = str_of(m.u.log.text.text, m.u.log.text.len);
        break;
    case DC_MSG_STATS:
        d["frames"] = m.u.stats.frames;
        d["dropped"] = m.u.stats.dropped;
        d["detect_mean_us"] = m.u.stats.detect_mean_us;
        d["detect_max_us"] = m.u.stats.detect_max_us;
        d["rate_mfps"] = m.u.stats.rate_mfps;
        d["uptime_ms"] = m.u.stats.uptime_ms;
        d["link"] = link_to_dict(m.u.stats.link);
        break;
    default: break; // the empty messages
    }
    return d;
}

// ---- framing ----------------------------------------------------------------

py::bytes frame_encode(const py::object &type_obj, uint32_t seq, const py::bytes &payload)
{
    uint8_t type = type_from_object(type_obj);
    if (seq > UINT16_MAX)
        throw py::value_error("frame: seq must be 0..65535");
    std::string p = bytes_view(payload);
    if (p.size() > DC_FRAME_MAX_PAYLOAD)
        throw py::value_error("frame: payload of " + std::to_string(p.size()) + " bytes is over the limit of " +
                              std::to_string(DC_FRAME_MAX_PAYLOAD));
    std::vector<uint8_t> out(DC_FRAME_MAX_ENCODED(p.size()));
    size_t n = 0;
    if (dc_frame_encode(type, static_cast<uint16_t>(seq), reinterpret_cast<const uint8_t *>(p.data()), p.size(),
                        out.data(), out.size(), &n) != DC_FRAME_OK)
        throw py::value_error("frame: cannot encode");
    return py::bytes(reinterpret_cast<const char *>(out.data()), n);
}

class FrameDecoder {
  public:
    explicit FrameDecoder(size_t max_payload) : buf_(DC_FRAME_DECODED_SIZE(check(max_payload)))
    {
        dc_frame_decoder_init(&d_, buf_.data(), buf_.size());
    }

    py::list feed(const py::bytes &data)
    {
        std::string bytes = bytes_view(data);
        const uint8_t *p = reinterpret_cast<const uint8_t *>(bytes.data());
        size_t left = bytes.size();
        py::list frames;
        while (left > 0) {
            dc_frame f;
            int got = 0;
            size_t used = dc_frame_decoder_feed(&d_, p, left, &f, &got);
            p += used;
            left -= used;
            if (got)
                frames.append(py::make_tuple(f.type, f.seq,
                                             py::bytes(reinterpret_cast<const char *>(f.payload), f.payload_len)));
        }
        return frames;
    }

    py::dict stats() const { return link_to_dict(d_.stats); }
    size_t max_payload() const { return buf_.size() - DC_FRAME_OVERHEAD; }

  private:
    static size_t check(size_t max_payload)
    {
        if (max_payload > DC_FRAME_MAX_PAYLOAD)
            throw py::value_error("FrameDecoder: max_payload is over the protocol limit of " +
                                  std::to_string(DC_FRAME_MAX_PAYLOAD));
        return max_payload;
    }
    std::vector<uint8_t> buf_;
    dc_frame_decoder d_;
};

py::bytes cobs_run(const py::bytes &data, bool encode)
{
    std::string in = bytes_view(data);
    std::vector<uint8_t> out(DC_COBS_MAX_ENCODED(in.size()));
    size_t n = 0;
    const uint8_t *p = reinterpret_cast<const uint8_t *>(in.data());
    dc_cobs_status s = encode ? dc_cobs_encode(p, in.size(), out.data(), out.size(), &n)
                              : dc_cobs_decode(p, in.size(), out.data(), out.size(), &n);
    if (s != DC_COBS_OK)
        throw py::value_error(s == DC_COBS_E_ZERO ? "COBS: 0x00 inside an encoded block"
                                                  : "COBS: a group runs past the end of the block");
    return py::bytes(reinterpret_cast<const char *>(out.data()), n);
}

} // namespace

void dotcal::bind_codec(py::module_ &m)
{
    m.attr("PROTOCOL_VERSION") = DC_PROTOCOL_VERSION;
    m.attr("FRAME_MAX_PAYLOAD") = DC_FRAME_MAX_PAYLOAD;
    m.attr("CALIB_VERSION") = DC_CALIB_VERSION;
    m.attr("CALIB_MAX_SIZE") = DC_CALIB_MAX_SIZE;
    py::dict types;
    for (int i = DC_MSG_TYPE_FIRST; i <= DC_MSG_TYPE_LAST; i++)
        types[dc_wire_type_name(static_cast<uint8_t>(i))] = i;
    m.attr("MESSAGE_TYPES") = types;
    py::dict naks;
    for (int i = 1; i <= DC_NAK_CODE_MAX; i++)
        naks[dc_nak_code_name(static_cast<uint16_t>(i))] = i;
    m.attr("NAK_CODES") = naks;

    m.def(
        "crc32c", [](const py::bytes &b) { std::string s = b; return dc_crc32c(s.data(), s.size()); },
        py::arg("data"), "CRC-32C (Castagnoli) of data, as used by frames and calibration records.");
    m.def(
        "cobs_encode", [](const py::bytes &b) { return cobs_run(b, true); }, py::arg("data"),
        "COBS-encode a block (no delimiter added).");
    m.def(
        "cobs_decode", [](const py::bytes &b) { return cobs_run(b, false); }, py::arg("data"),
        "Decode one COBS block (without delimiter); ValueError if malformed.");
    m.def("frame_encode", &frame_encode, py::arg("type"), py::arg("seq"), py::arg("payload"),
          "One frame, both 0x00 delimiters included: 0x00 COBS(header payload CRC-32C) 0x00.");
    py::class_<FrameDecoder>(m, "FrameDecoder",
                             "Streaming frame decoder (common/frame.c): feed arbitrary chunks, get whole frames.")
        .def(py::init<size_t>(), py::arg("max_payload") = static_cast<size_t>(DC_FRAME_MAX_PAYLOAD))
        .def("feed", &FrameDecoder::feed, py::arg("data"),
             "Consume bytes; returns the list of complete valid frames as (type, seq, payload).")
        .def_property_readonly("stats", &FrameDecoder::stats,
                               "Counters: frames, cobs_errors, crc_errors, oversize, too_short, bad_version, bad_length.")
        .def_property_readonly("max_payload", &FrameDecoder::max_payload);
    m.def("encode_message", &encode_message, py::arg("type"), py::arg("fields"),
          "Payload bytes of a message given as a dict (keys: see dotcal.protocol). ValueError names the error.");
    m.def("decode_message", &decode_message, py::arg("type"), py::arg("payload"),
          "Dict of a message payload; ValueError names the error.");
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
