// Registration functions of the native module's parts (one .cpp file each).
#pragma once

#include <pybind11/pybind11.h>

namespace dotcal {
void bind_target(pybind11::module_ &m); // bind_target.cpp: target spec parser
void bind_codec(pybind11::module_ &m);  // bind_codec.cpp: frames, messages, calibration record
void bind_vision(pybind11::module_ &m); // bind_vision.cpp: the camera's dot detector
void bind_solver(pybind11::module_ &m); // solver/: calibration solver
void bind_render(pybind11::module_ &m); // bind_render.cpp: ground-truth renderer
} // namespace dotcal
