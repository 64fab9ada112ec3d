// sensvla.sim's native half: simulate() writes a dataset directory as
// `sensvla simulate` does (sim/simulator.h, one MCAP per sequence). The
// Gymnasium environment's session is env_bindings.cpp.
#include "sim/presets.h"
#include "sim/simulator.h"
#include "python/bindings.h"

namespace sensvla::python {
namespace {

py::list simulate(const std::string& out, int sequences, uint64_t seed, const std::string& preset,
                  const std::string& scenario, double duration_s, bool faults, int jobs) {
  sim::SimOptions o;
  o.preset = sim::preset_by_name(preset);
  o.scenario = scenario;
  o.duration_s = duration_s;
  o.seed = seed;
  o.faults = faults;
  sim::validate(o);
  if (sequences < 1) throw_bad_input("simulate sequences " + std::to_string(sequences) + ": expected >= 1");
  std::vector<sim::SequenceResult> results;
  {
    py::gil_scoped_release release;
    results = sim::simulate_dataset(o, out, sequences, jobs);
  }
  py::list l;
  for (const auto& r : results) {
    py::dict d;
    d["index"] = r.index;
    d["path"] = r.path;
    d["scenario"] = r.scenario;
    d["messages"] = r.messages;
    d["sim_seconds"] = r.sim_seconds;
    d["loading_cycles"] = r.loading_cycles;
    l.append(d);
  }
  return l;
}

}  // namespace

void bind_sim(py::module_& m) {
  m.def("simulate", &simulate, py::arg("out"), py::arg("sequences") = 1, py::arg("seed") = 0,
        py::arg("preset") = "demo", py::arg("scenario") = "mixed", py::arg("duration_s") = 60.0,
        py::arg("faults") = true, py::arg("jobs") = 1);
}

}  // namespace sensvla::python
