// The compiled self-motion trace's bindings, added to loadopt_ros._native by module.cpp.
#pragma once

#include <pybind11/pybind11.h>

namespace loadopt {

void bind_trace(pybind11::module_& mod);

}  // namespace loadopt
