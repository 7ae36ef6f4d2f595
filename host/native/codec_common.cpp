#include "codec_common.hpp"

namespace dotcal::codec {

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

[[noreturn]] void throw_wire(uint8_t type, dc_wire_status s, dc_calib_status calib)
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

const char *const kLinkKeys[kLinkCounters] = {"frames",    "cobs_errors", "crc_errors", "oversize",
                                 "too_short", "bad_version", "bad_length"};

uint32_t *link_fields(dc_frame_stats &s, int i)
{
    uint32_t *v[] = {&s.frames, &s.cobs_errors, &s.crc_errors, &s.oversize, &s.too_short, &s.bad_version, &s.bad_length};
    return v[i];
}

py::dict link_to_dict(dc_frame_stats s)
{
    py::dict d;
    for (int i = 0; i < kLinkCounters; i++)
        d[kLinkKeys[i]] = *link_fields(s, i);
    return d;
}

} // namespace dotcal::codec
