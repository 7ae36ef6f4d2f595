// Python bindings of the link layer (common/crc32c, cobs, frame): the
// camera's own C code, so the host frames bytes exactly as the camera does.
#include <cstdint>
#include <string>
#include <vector>

#include "bindings.hpp"
#include "codec_common.hpp"

extern "C" {
#include "common/cobs.h"
#include "common/crc32c.h"
#include "common/frame.h"
}

namespace py = pybind11;
using namespace dotcal::codec;

namespace {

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

void dotcal::bind_framing(py::module_ &m)
{
    m.attr("FRAME_MAX_PAYLOAD") = DC_FRAME_MAX_PAYLOAD;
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
}
