// Placeholder until this part of the native module exists.
#include "bindings.hpp"

void dotcal::bind_solver(pybind11::module_ &) {}
