// The pieces of sensvla._native, one function per Python submodule, and the
// error model at the boundary. Every binding converts at the edge only:
// numpy arrays in (checked for dtype and shape, BadInput otherwise), torch
// tensors out as the very tensors the C++ code made (torch's pybind11
// casters wrap them, no copy).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/stl.h>
#include <torch/extension.h>

#include "core/error.h"

namespace sensvla::python {

namespace py = pybind11;

// sensvla::Error BadInput -> ValueError, Internal -> RuntimeError, with the
// CLI's one-line message.
void register_errors(py::module_& m);

void bind_policy(py::module_& m);   // Policy.load / act / act_batch
void bind_data(py::module_& m);     // Dataset over indexed recordings, the C++ Loader for tests
void bind_io(py::module_& m);       // read_mcap
void bind_sim(py::module_& m);      // simulate(): a dataset directory
void bind_env(py::module_& m);      // the simulator session behind WheelLoaderEnv
void bind_testing(py::module_& m);  // fixtures the pytest suite compares against

// A numpy array of `dtype` with exactly `shape` (-1: any size), C-contiguous;
// BadInput naming `what` otherwise.
py::array checked_array(const py::handle& value, const std::string& what, const py::dtype& dtype,
                        const std::vector<int64_t>& shape);

}  // namespace sensvla::python
