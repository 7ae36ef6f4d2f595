#include "codec_common.hpp"

#include <cstddef>
#include <iterator>

namespace dotcal::codec {

namespace {

// The codec's statuses count down from 0 without a gap, so -status indexes
// their names.
template <size_t N> const char *name_of(const char *const (&names)[N], int status)
{
    return status <= 0 && -status < static_cast<int>(N) ? names[-status] : "unknown";
}

} // namespace

const char *wire_error_name(dc_wire_status s)
{
    static const char *const names[] = {"ok",     "arg",   "type",     "space",  "short", "trailing",
                                        "string", "range", "reserved", "target", "count", "calib"};
    static_assert(std::size(names) == 1 - DC_WIRE_E_CALIB, "one name per dc_wire_status");
    return name_of(names, s);
}

const char *calib_error_name(dc_calib_status s)
{
    static const char *const names[] = {"ok", "arg", "space", "short", "magic", "version", "length",
                                        "crc", "reserved", "serial", "image_size", "model", "focal",
                                        "principal", "skew", "dist", "section", "pose", "table"};
    static_assert(std::size(names) == 1 - DC_CALIB_E_TABLE, "one name per dc_calib_status");
    return name_of(names, s);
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
