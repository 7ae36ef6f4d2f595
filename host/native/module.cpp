// The dotcal._native module: one pybind11 module, each part registering
// its own functions from its own file.
#include "bindings.hpp"

PYBIND11_MODULE(_native, m)
{
    m.doc() = "dotcal native core: wire codec, target spec, detector, solver, renderer";
    dotcal::bind_target(m);
    dotcal::bind_codec(m);
    dotcal::bind_vision(m);
    dotcal::bind_solver(m);
    dotcal::bind_render(m);
}
