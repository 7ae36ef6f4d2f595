// Python bindings of the wire messages (common/wire): the camera's own C
// codec, so the host cannot drift from it. Messages are plain dicts; the keys
// of each type are listed in host/dotcal/protocol.py. Every error is a
// ValueError naming what is wrong (a value of the wrong Python type raises
// FieldError, which is a TypeError too).
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "codec_common.hpp"
#include "convert.hpp"

extern "C" {
#include "common/frame.h"
#include "common/wire.h"
#include "firmware/vision/detect.h"
}

namespace py = pybind11;
using dotcal::convert::Fields;
using namespace dotcal::codec;

// The wire carries the detector's status numbers unchanged (the reasons are
// checked by tests/c/common/test_wire.c, so a new reason fails a test, not the build).
static_assert(DC_WIRE_STATUS_MAX == DC_DETECT_NOT_FOUND, "DOTS status range out of step with detect.h");

namespace {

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

const char *const kModes[] = {"free_run", "trigger", "single"};

// A field of a C struct and its key in the message's dict, for the fields
// that encoding and decoding treat alike.
template <typename Struct, typename T> struct Field {
    const char *key;
    T Struct::*field;
};

// The Q16.16 fields of a DOTS dot, in their order in its dict: those of
// every dot, and those a measured DOTS adds.
using Q16Field = Field<dc_wire_dot, dc_q16>;
constexpr Q16Field kDotShape[] = {{"u", &dc_wire_dot::u},
                                  {"v", &dc_wire_dot::v},
                                  {"major", &dc_wire_dot::major},
                                  {"minor", &dc_wire_dot::minor},
                                  {"angle_deg", &dc_wire_dot::angle_deg},
                                  {"residual", &dc_wire_dot::residual}};
constexpr Q16Field kDotMeasured[] = {
    {"x_mm", &dc_wire_dot::x_mm}, {"y_mm", &dc_wire_dot::y_mm}, {"radius_mm", &dc_wire_dot::radius_mm}};

// STATS' 32-bit counters, in their order in its dict.
using StatsCounter = Field<dc_msg_stats, uint32_t>;
constexpr StatsCounter kStatsCounters[] = {{"frames", &dc_msg_stats::frames},
                                           {"dropped", &dc_msg_stats::dropped},
                                           {"detect_mean_us", &dc_msg_stats::detect_mean_us},
                                           {"detect_max_us", &dc_msg_stats::detect_max_us},
                                           {"rate_mfps", &dc_msg_stats::rate_mfps}};

struct MessageInput {
    dc_msg m;
    std::vector<dc_wire_dot> dots;
    std::string record;
    std::string pixels; // PREVIEW_CHUNK's data, borrowed by m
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
        for (const Q16Field &q : kDotShape)
            d.*q.field = static_cast<dc_q16>(g.fixed(q.key, 16, 15));
        d.contrast = static_cast<uint16_t>(g.integer("contrast", 0, UINT16_MAX));
        d.edge_points = static_cast<uint16_t>(g.integer("edge_points", 0, UINT16_MAX));
        if (measured)
            for (const Q16Field &q : kDotMeasured)
                d.*q.field = static_cast<dc_q16>(g.fixed(q.key, 16, 15));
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
    case DC_MSG_PREVIEW:
        m.u.preview.max_width = static_cast<uint16_t>(f.integer("max_width", 0, UINT16_MAX));
        m.u.preview.max_chunk = static_cast<uint16_t>(f.integer("max_chunk", 0, UINT16_MAX));
        m.u.preview.max_rate_mfps = static_cast<uint32_t>(f.integer("max_rate_mfps", 0, UINT32_MAX));
        break;
    case DC_MSG_PREVIEW_CHUNK: {
        dc_msg_preview_chunk &c = m.u.preview_chunk;
        c.frame_id = static_cast<uint32_t>(f.integer("frame_id", 0, UINT32_MAX));
        c.width = static_cast<uint16_t>(f.integer("width", 0, UINT16_MAX));
        c.height = static_cast<uint16_t>(f.integer("height", 0, UINT16_MAX));
        c.scale = static_cast<uint16_t>(f.integer("scale", 0, UINT16_MAX));
        c.offset = static_cast<uint32_t>(f.integer("offset", 0, UINT32_MAX));
        in.pixels = f.raw("data");
        if (in.pixels.size() > DC_PREVIEW_MAX_CHUNK)
            throw_wire(type, DC_WIRE_E_RANGE);
        c.length = static_cast<uint16_t>(in.pixels.size());
        c.data = reinterpret_cast<const uint8_t *>(in.pixels.data());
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
        for (const StatsCounter &q : kStatsCounters)
            s.*q.field = static_cast<uint32_t>(f.integer(q.key, 0, UINT32_MAX));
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
        for (const Q16Field &q : kDotShape)
            e[q.key] = q16_to_double(w.*q.field);
        e["contrast"] = w.contrast;
        e["edge_points"] = w.edge_points;
        if (measured)
            for (const Q16Field &q : kDotMeasured)
                e[q.key] = q16_to_double(w.*q.field);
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
    using namespace py::literals;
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
    case DC_MSG_PREVIEW:
        d = py::dict("max_width"_a = m.u.preview.max_width, "max_chunk"_a = m.u.preview.max_chunk,
                     "max_rate_mfps"_a = m.u.preview.max_rate_mfps);
        break;
    case DC_MSG_PREVIEW_CHUNK: {
        const dc_msg_preview_chunk &c = m.u.preview_chunk;
        d = py::dict("frame_id"_a = c.frame_id, "width"_a = c.width, "height"_a = c.height, "scale"_a = c.scale,
                     "offset"_a = c.offset, "data"_a = py::bytes(reinterpret_cast<const char *>(c.data), c.length));
        break;
    }
    case DC_MSG_ACK:
        d = py::dict("acked_type"_a = m.u.ack.acked_type, "acked_seq"_a = m.u.ack.acked_seq,
                     "value"_a = m.u.ack.value);
        break;
    case DC_MSG_NAK:
        d = py::dict("acked_type"_a = m.u.nak.acked_type, "acked_seq"_a = m.u.nak.acked_seq, "code"_a = m.u.nak.code,
                     "text"_a = str_of(m.u.nak.text.text, m.u.nak.text.len));
        break;
    case DC_MSG_LOG:
        d = py::dict("level"_a = m.u.log.level, "uptime_ms"_a = m.u.log.uptime_ms,
                     "text"_a = str_of(m.u.log.text.text, m.u.log.text.len));
        break;
    case DC_MSG_STATS:
        for (const StatsCounter &q : kStatsCounters)
            d[q.key] = m.u.stats.*q.field;
        d["uptime_ms"] = m.u.stats.uptime_ms;
        d["link"] = link_to_dict(m.u.stats.link);
        break;
    default: break; // the empty messages
    }
    return d;
}

} // namespace

void dotcal::bind_messages(py::module_ &m)
{
    m.attr("PROTOCOL_VERSION") = DC_PROTOCOL_VERSION;
    py::dict types;
    for (int i = DC_MSG_TYPE_FIRST; i <= DC_MSG_TYPE_LAST; i++)
        types[dc_wire_type_name(static_cast<uint8_t>(i))] = i;
    m.attr("MESSAGE_TYPES") = types;
    py::dict naks;
    for (int i = 1; i <= DC_NAK_CODE_MAX; i++)
        naks[dc_nak_code_name(static_cast<uint16_t>(i))] = i;
    m.attr("NAK_CODES") = naks;
    m.def("encode_message", &encode_message, py::arg("type"), py::arg("fields"),
          "Payload bytes of a message given as a dict (keys: see dotcal.device.protocol). ValueError names the error.");
    m.def("decode_message", &decode_message, py::arg("type"), py::arg("payload"),
          "Dict of a message payload; ValueError names the error.");
}
