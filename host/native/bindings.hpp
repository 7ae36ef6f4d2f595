// Registration functions of the native modules' parts (one .cpp file each).
#pragma once

#include <pybind11/pybind11.h>

namespace dotcal {
// dotcal._native: the product
void bind_target(pybind11::module_ &m);   // bind_target.cpp: target spec parser
void bind_framing(pybind11::module_ &m);  // bind_framing.cpp: CRC-32C, COBS, frames
void bind_messages(pybind11::module_ &m); // bind_messages.cpp: wire messages
void bind_record(pybind11::module_ &m);   // bind_record.cpp: calibration record
void bind_vision(pybind11::module_ &m);   // bind_vision.cpp: the camera's dot detector
void bind_solver(pybind11::module_ &m);   // bind_solver.cpp: calibration solver
void bind_camera(pybind11::module_ &m);   // bind_camera.cpp: the camera model and the board pose
// dotcal._render: the emulator's ground-truth renderer, for tests and benchmarks only
void bind_render(pybind11::module_ &m); // bind_render.cpp
} // namespace dotcal
