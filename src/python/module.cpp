// sensvla._native: the extension module behind the `sensvla` package
// (python/sensvla). The package imports torch first, so the LibTorch this
// module links by soname is the one torch loaded (one LibTorch per process).
#include "python/bindings.h"

PYBIND11_MODULE(_native, m) {
  namespace sp = sensvla::python;
  m.doc() = "sensVLA C++ core: Policy, dataset, MCAP reading, simulator session";
  sp::register_errors(m);
  sp::bind_policy(m);
  sp::bind_data(m);
  sp::bind_io(m);
  sp::bind_sim(m);
  sp::bind_env(m);
  sp::bind_testing(m);
}
