// sensvla._native.testing: what the pytest suite compares the Python API
// against, computed in C++ alone. write_tiny_checkpoint makes the policy
// tests' tiny random checkpoint (the tiny Qwen3-VL of vlm/random_checkpoint.h
// with the real tokenizer, statistics with non-trivial means and scales);
// reference_observation draws a deterministic observation in C++ and
// reference_act runs Policy::act on that C++ Observation directly, so the
// Python path (dict -> checked arrays -> Observation) is tested bit for bit
// against a call that never crossed the boundary.
#include <chrono>
#include <cmath>
#include <cstring>

#include "core/build_paths.h"
#include "core/config.h"
#include "core/norm_stats.h"
#include "lidar/encoder.h"
#include "lidar/encoder_io.h"
#include "policy/checkpoint.h"
#include "policy/model.h"
#include "policy/policy.h"
#include "python/bindings.h"
#include "vlm/random_checkpoint.h"

namespace sensvla::python {
namespace {

template <size_t N>
ComponentStats stats_of(const std::array<const char*, N>& names, double scale) {
  ComponentStats s;
  for (size_t i = 0; i < N; ++i) {
    s.names.push_back(names[i]);
    s.mean.push_back(0.1 * (i + 1));
    s.std.push_back(scale * (1.0 + 0.25 * i));
    s.min.push_back(-10);
    s.max.push_back(10);
    s.q01.push_back(-5);
    s.q99.push_back(5);
  }
  s.count = 100;
  return s;
}

// DIR/vlm (+ DIR/bev for sensvla) and DIR/ckpt; returns DIR/ckpt.
std::string write_tiny_checkpoint(const std::string& dir, const std::string& kind) {
  vlm::RandomCheckpointOptions vo;
  vo.tokenizer_json = build_paths::qwen3_tokenizer_json();
  vlm::write_random_checkpoint(dir + "/vlm", vlm::tiny_qwen3vl_config(3), vo);
  Config config = load_config(build_paths::source_path("configs/tiny.toml"));
  config.vlm.checkpoint = dir + "/vlm";
  config.expert.dropout = 0.0;
  std::string bev;
  policy::ModelKind model_kind = policy::ModelKind::Baseline;
  if (kind == "sensvla") {
    model_kind = policy::ModelKind::SensVLA;
    bev = dir + "/bev";
    torch::manual_seed(77);
    lidar::PointPillarsEncoder encoder(config.lidar);
    lidar::save_encoder(*encoder, config, bev);
  } else if (kind != "baseline") {
    throw_bad_input("kind '" + kind + "': expected baseline or sensvla");
  }
  auto model = policy::build_policy_model(config, model_kind, torch::kCPU, "", bev);
  {
    // Open the LoRA adapters so every input matters (fresh LoRA B = 0 hides them).
    torch::NoGradGuard ng;
    for (auto& [n, p] : model->policy_parameters())
      if (n.find("lora_B") != std::string::npos) p.normal_(0, 0.02);
  }
  NormStats stats{stats_of(kStateNames, 0.5), stats_of(kActionNames, 2.0)};
  policy::save_policy_checkpoint(model, stats, dir + "/ckpt");
  return dir + "/ckpt";
}

uint8_t lcg_byte(uint64_t* x) {
  *x = *x * 6364136223846793005ull + 1442695040888963407ull;
  return static_cast<uint8_t>(*x >> 56);
}

policy::Observation make_observation(uint64_t seed, int history, int64_t points, bool cameras) {
  policy::Observation o;
  uint64_t x = seed;
  for (auto* cam : {&o.front, &o.rear}) {
    if (!cameras) continue;
    policy::RgbImage img{96, 128, std::vector<uint8_t>(96 * 128 * 3)};
    for (auto& p : img.pixels) p = lcg_byte(&x);
    *cam = img;
  }
  for (int i = 0; i < kStateDim; ++i) o.state[i] = 0.3f * static_cast<float>((i + seed) % 5) - 0.4f;
  for (int k = 0; k < history; ++k) {
    std::array<float, kStateDim> s{};
    for (int i = 0; i < kStateDim; ++i) s[i] = 0.05f * static_cast<float>(k) - 0.02f * static_cast<float>(i);
    o.history.push_back(s);
  }
  for (int64_t p = 0; p < points; ++p) {
    float a = 0.37f * static_cast<float>(p + static_cast<int64_t>(seed));
    o.points.insert(o.points.end(), {15.0f * std::cos(a), 10.0f * std::sin(a), 0.5f * std::sin(3 * a), 0.5f,
                                     0.01f * static_cast<float>(p % 50)});
  }
  o.prompt = seed % 2 ? "load the truck from the pile" : "drive to the tunnel exit";
  return o;
}

template <class T>
py::array_t<T> array_of(const std::vector<T>& v, std::vector<py::ssize_t> shape) {
  py::array_t<T> a(shape);
  std::memcpy(a.mutable_data(), v.data(), v.size() * sizeof(T));
  return a;
}

py::dict observation_dict(const policy::Observation& o) {
  py::dict d;
  for (auto [key, cam] : {std::pair{"front", &o.front}, std::pair{"rear", &o.rear}})
    d[key] = *cam ? py::object(array_of((*cam)->pixels, {(*cam)->height, (*cam)->width, 3})) : py::none();
  d["points"] = array_of(o.points, {static_cast<py::ssize_t>(o.points.size() / 5), 5});
  d["state"] = array_of(std::vector<float>(o.state.begin(), o.state.end()), {kStateDim});
  std::vector<float> h;
  for (const auto& s : o.history) h.insert(h.end(), s.begin(), s.end());
  d["history"] = array_of(h, {static_cast<py::ssize_t>(o.history.size()), kStateDim});
  d["prompt"] = o.prompt;
  return d;
}

// Wall ms of each of `n` Policy::act calls on one C++ observation (the
// baseline the Python call's overhead is measured against).
std::vector<double> time_act(policy::Policy& p, uint64_t seed, int history, int64_t points, int n) {
  policy::Observation o = make_observation(seed, history, points, true);
  std::vector<double> ms;
  for (int i = 0; i < n; ++i) {
    auto start = std::chrono::steady_clock::now();
    p.act(o);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
  }
  return ms;
}

}  // namespace

void bind_testing(py::module_& root) {
  py::module_ m = root.def_submodule("testing", "C++-only references for the pytest suite");
  m.def("write_tiny_checkpoint", [](const std::string& dir, const std::string& kind) {
    py::gil_scoped_release release;
    return write_tiny_checkpoint(dir, kind);
  }, py::arg("dir"), py::arg("kind") = "baseline");
  m.def("reference_observation", [](uint64_t seed, int history, int64_t points, bool cameras) {
    return observation_dict(make_observation(seed, history, points, cameras));
  }, py::arg("seed"), py::arg("history") = 10, py::arg("points") = 2000, py::arg("cameras") = true);
  m.def("reference_act", [](policy::Policy& p, uint64_t seed, int history, int64_t points, bool cameras,
                            bool no_cam, bool no_bev, bool no_state_hist) {
    policy::Observation o = make_observation(seed, history, points, cameras);
    policy::ActionChunk c;
    {
      py::gil_scoped_release release;
      c = p.act(o, policy::Ablation{no_cam, no_bev, no_state_hist});
    }
    return array_of(c.values, {c.steps, kActionDim});
  }, py::arg("policy"), py::arg("seed"), py::arg("history") = 10, py::arg("points") = 2000,
     py::arg("cameras") = true, py::arg("no_cam") = false, py::arg("no_bev") = false,
     py::arg("no_state_hist") = false);
  m.def("time_act", [](policy::Policy& p, uint64_t seed, int history, int64_t points, int n) {
    py::gil_scoped_release release;
    return time_act(p, seed, history, points, n);
  }, py::arg("policy"), py::arg("seed"), py::arg("history") = 10, py::arg("points") = 2000, py::arg("n") = 20);
}

}  // namespace sensvla::python
