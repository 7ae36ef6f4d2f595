// What the three codec bindings (bind_framing, bind_messages, bind_record)
// share: the names of the C codec's status codes, the message type of a
// Python value, the link counters and the fixed-point conversions.
#pragma once

#include <cmath>
#include <cstdint>
#include <string>

#include <pybind11/pybind11.h>

extern "C" {
#include "common/calib.h"
#include "common/frame.h"
#include "common/wire.h"
}

namespace dotcal::codec {

namespace py = pybind11;

const char *wire_error_name(dc_wire_status s);
const char *calib_error_name(dc_calib_status s);
// ValueError "calibration record: NAME: text".
[[noreturn]] void throw_calib(dc_calib_status s);
// The message type's name, or "type N".
std::string type_label(uint8_t type);
// ValueError "TYPE: NAME: text", with the record's cause for DC_WIRE_E_CALIB.
[[noreturn]] void throw_wire(uint8_t type, dc_wire_status s, dc_calib_status calib = DC_CALIB_OK);
// A message type given by name or number.
uint8_t type_from_object(const py::object &t);
inline std::string bytes_view(const py::bytes &b) { return std::string(b); }

// The frame decoder's counters, in the order of the STATS message.
inline constexpr int kLinkCounters = 7;
extern const char *const kLinkKeys[kLinkCounters];
uint32_t *link_fields(dc_frame_stats &s, int i);
py::dict link_to_dict(dc_frame_stats s);

inline double q16_to_double(int32_t v) { return static_cast<double>(v) / 65536.0; }
inline double q32_to_double(int64_t v) { return std::ldexp(static_cast<double>(v), -32); }
inline double q48_to_double(int64_t v) { return std::ldexp(static_cast<double>(v), -48); }
inline double q30_to_double(int32_t v) { return std::ldexp(static_cast<double>(v), -30); }

} // namespace dotcal::codec
