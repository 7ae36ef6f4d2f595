// The dotcal._native module: one pybind11 module, each part registering
// its own functions from its own file.
#include <string>

#include "bindings.hpp"
#include "convert.hpp"

namespace py = pybind11;

namespace {

// Tests and benchmarks written before the renderer moved to dotcal._render
// call it as _native.render_board etc.; a name the module lacks is looked up
// there (PEP 562). The wheel has no _render, so in an installed tool such a
// name stays missing, and tests/py/test_camera_isolation.py checks that no
// module of the tool reaches for it.
py::object renderer_attribute(const std::string &name)
{
    if (name.rfind("__", 0) != 0) {
        try {
            py::module_ render = py::module_::import("dotcal._render");
            if (py::hasattr(render, name.c_str()))
                return render.attr(name.c_str());
        } catch (py::error_already_set &e) {
            if (!e.matches(PyExc_ImportError))
                throw;
        }
    }
    throw py::attribute_error("module 'dotcal._native' has no attribute '" + name + "'");
}

} // namespace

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
    m.def("__getattr__", &renderer_attribute, py::arg("name"));
}
