// The dotcal._render module: the emulator's ground-truth renderer
// (firmware/hal/emu/render/) with its own copy of OpenCV's camera model. It
// is the oracle the tests hold the product's model against, so the product
// never calls it; the wheel leaves it out (DOTCAL_WITH_RENDER=OFF).
#include "bindings.hpp"
#include "convert.hpp"

PYBIND11_MODULE(_render, m)
{
    m.doc() = "dotcal ground-truth renderer: boards rendered under a known camera and pose, for tests";
    dotcal::convert::register_errors(m);
    dotcal::bind_render(m);
}
