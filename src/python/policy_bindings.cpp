// sensvla.Policy: policy::Policy (policy/policy.h) behind a dict
// observation. The dict's arrays are checked here and copied once into the
// C++ Observation (the Policy's own input type owns its pixels); the chunk
// comes back as a numpy [A, 6] float32 array in physical units. The GIL is
// released while the model runs, so other Python threads go on.
//
// Observation keys: front, rear (H x W x 3 uint8 or None), points [N, 5]
// float32 (lidar_front frame), state [20], history [L, 20] (float32,
// oldest first), prompt (str). act_batch takes the same keys stacked on a
// leading B axis (points: a list of B [N_b, 5] arrays, prompt: a list of B
// strings or one string) and calls act once per row: the Policy API is
// single-observation, so the batch is a convenience, not a batched forward.
#include <chrono>
#include <cstring>

#include "core/error.h"
#include "policy/policy.h"
#include "python/bindings.h"

namespace sensvla::python {
namespace {

using policy::Observation;
using policy::Policy;

// Wall ms of the last Policy::act inside act() (the benchmark's C++ side of
// the same call; the rest of the Python call is the binding's overhead).
thread_local double last_act_ms = 0;

py::object item(const py::dict& d, const char* key, bool required = true) {
  if (!d.contains(key)) {
    if (required) throw_bad_input(std::string("observation: missing key '") + key + "'");
    return py::none();
  }
  return d[key];
}

std::optional<policy::RgbImage> image_of(const py::handle& value, const std::string& what) {
  if (value.is_none()) return std::nullopt;
  py::array a = checked_array(value, what, py::dtype::of<uint8_t>(), {-1, -1, 3});
  policy::RgbImage img{a.shape(0), a.shape(1), std::vector<uint8_t>(static_cast<size_t>(a.size()))};
  std::memcpy(img.pixels.data(), a.data(), img.pixels.size());
  return img;
}

std::vector<float> floats_of(const py::handle& value, const std::string& what, const std::vector<int64_t>& shape) {
  py::array a = checked_array(value, what, py::dtype::of<float>(), shape);
  const float* p = static_cast<const float*>(a.data());
  return std::vector<float>(p, p + a.size());
}

// One observation from the values of one dict (or one row of a batch).
Observation observation_of(const py::handle& front, const py::handle& rear, const py::handle& points,
                           const py::handle& state, const py::handle& history, const py::handle& prompt,
                           const std::string& where) {
  Observation o;
  o.front = image_of(front, where + "front");
  o.rear = image_of(rear, where + "rear");
  o.points = points.is_none() ? std::vector<float>{} : floats_of(points, where + "points", {-1, 5});
  std::vector<float> s = floats_of(state, where + "state", {kStateDim});
  std::copy(s.begin(), s.end(), o.state.begin());
  std::vector<float> h = floats_of(history, where + "history", {-1, kStateDim});
  for (size_t k = 0; k < h.size() / kStateDim; ++k) {
    std::array<float, kStateDim> row{};
    std::copy_n(h.begin() + static_cast<std::ptrdiff_t>(k * kStateDim), kStateDim, row.begin());
    o.history.push_back(row);
  }
  if (!py::isinstance<py::str>(prompt)) throw_bad_input(where + "prompt: expected a str");
  o.prompt = prompt.cast<std::string>();
  return o;
}

py::array_t<float> chunk_array(const policy::ActionChunk& c) {
  py::array_t<float> out({c.steps, static_cast<int64_t>(kActionDim)});
  std::memcpy(out.mutable_data(), c.values.data(), c.values.size() * sizeof(float));
  return out;
}

py::array_t<float> act(Policy& p, const py::dict& d, bool no_cam, bool no_bev, bool no_state_hist) {
  Observation o = observation_of(item(d, "front", false), item(d, "rear", false), item(d, "points", false),
                                 item(d, "state"), item(d, "history"), item(d, "prompt"), "observation.");
  policy::ActionChunk c;
  {
    py::gil_scoped_release release;
    const auto start = std::chrono::steady_clock::now();
    c = p.act(o, policy::Ablation{no_cam, no_bev, no_state_hist});
    last_act_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }
  return chunk_array(c);
}

// Row b of a stacked value (None stays None).
py::object row(const py::object& value, int64_t b) {
  if (value.is_none()) return value;
  return value[py::int_(b)];
}

py::array_t<float> act_batch(Policy& p, const py::dict& d, bool no_cam, bool no_bev, bool no_state_hist) {
  py::object state = item(d, "state"), history = item(d, "history"), prompt = item(d, "prompt");
  py::object front = item(d, "front", false), rear = item(d, "rear", false), points = item(d, "points", false);
  const int64_t b = static_cast<int64_t>(py::len(state));
  std::vector<Observation> rows;
  for (int64_t i = 0; i < b; ++i) {
    py::object text = py::isinstance<py::str>(prompt) ? prompt : row(prompt, i);
    rows.push_back(observation_of(row(front, i), row(rear, i), row(points, i), row(state, i), row(history, i), text,
                                  "observation[" + std::to_string(i) + "]."));
  }
  std::vector<policy::ActionChunk> chunks(static_cast<size_t>(b));
  {
    py::gil_scoped_release release;
    for (int64_t i = 0; i < b; ++i) chunks[i] = p.act(rows[i], policy::Ablation{no_cam, no_bev, no_state_hist});
  }
  const int64_t steps = b ? chunks[0].steps : 0;
  py::array_t<float> out({b, steps, static_cast<int64_t>(kActionDim)});
  for (int64_t i = 0; i < b; ++i)
    std::memcpy(out.mutable_data() + i * steps * kActionDim, chunks[i].values.data(),
                chunks[i].values.size() * sizeof(float));
  return out;
}

}  // namespace

void bind_policy(py::module_& m) {
  py::class_<Policy>(m, "Policy")
      .def_static("load", [](const std::string& path, const std::string& device) {
            py::gil_scoped_release release;
            return Policy::load(path, device);
          }, py::arg("path"), py::arg("device") = "cpu")
      .def("act", &act, py::arg("observation"), py::arg("no_cam") = false, py::arg("no_bev") = false,
           py::arg("no_state_hist") = false)
      .def("act_batch", &act_batch, py::arg("observations"), py::arg("no_cam") = false,
           py::arg("no_bev") = false, py::arg("no_state_hist") = false)
      .def_property_readonly("uses_lidar", &Policy::uses_lidar)
      .def_property_readonly("history_length", [](const Policy& p) { return p.config().data.history_length; })
      .def("last_stage_ms", &Policy::last_stage_ms);
  m.def("last_act_ms", [] { return last_act_ms; });
}

}  // namespace sensvla::python
