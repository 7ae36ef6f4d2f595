// The dotcal._native module: one pybind11 module, each part registering
// its own functions from its own file. The renderer is not here: it is the
// tests' oracle, a module of its own (dotcal._render, render_module.cpp).
#include "bindings.hpp"
#include "convert.hpp"

PYBIND11_MODULE(_native, m)
{
    m.doc() = "dotcal native core: wire codec, target spec, detector, camera model, solver";
    dotcal::convert::register_errors(m);
    dotcal::bind_target(m);
    dotcal::bind_framing(m);
    dotcal::bind_messages(m);
    dotcal::bind_record(m);
    dotcal::bind_vision(m);
    dotcal::bind_camera(m);
    dotcal::bind_solver(m);
}
