// The Python face of the project's error model (core/error.h): bad input a
// caller handed us is a ValueError, a broken invariant a RuntimeError; the
// message is the CLI's one line. checked_array is where numpy inputs meet
// that model.
#include <sstream>

#include "core/error.h"
#include "python/bindings.h"

namespace sensvla::python {

void register_errors(py::module_& m) {
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      if (e.kind() == Error::Kind::BadInput)
        PyErr_SetString(PyExc_ValueError, e.what());
      else
        PyErr_SetString(PyExc_RuntimeError, e.what());
    }
  });
  m.attr("BAD_INPUT_EXIT_CODE") = 2;
}

namespace {
std::string shape_text(const std::vector<int64_t>& shape) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < shape.size(); ++i) s << (i ? ", " : "") << (shape[i] < 0 ? std::string("N") : std::to_string(shape[i]));
  s << "]";
  return s.str();
}
}  // namespace

py::array checked_array(const py::handle& value, const std::string& what, const py::dtype& dtype,
                        const std::vector<int64_t>& shape) {
  if (!py::isinstance<py::array>(value))
    throw_bad_input(what + ": expected a numpy array " + shape_text(shape) + ", got " +
                    std::string(py::str(py::type::of(value).attr("__name__"))));
  auto array = py::reinterpret_borrow<py::array>(value);
  if (!array.dtype().is(dtype))
    throw_bad_input(what + ": expected dtype " + py::str(py::handle(dtype)).cast<std::string>() + ", got " +
                    py::str(py::handle(array.dtype())).cast<std::string>());
  std::vector<int64_t> got(array.shape(), array.shape() + array.ndim());
  bool ok = got.size() == shape.size();
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || shape[i] == got[i];
  if (!ok) throw_bad_input(what + ": expected shape " + shape_text(shape) + ", got " + shape_text(got));
  return py::array::ensure(array, py::array::c_style);
}

}  // namespace sensvla::python
