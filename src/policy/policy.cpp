// Policy: raw observation -> model inputs (the preprocessing transforms in
// order) -> PolicyModel::sample -> physical-unit chunk.
#include "policy/policy.h"

#include <ATen/CPUGeneratorImpl.h>
#include <c10/core/InferenceMode.h>
#include <torch/cuda.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>

#include "core/device.h"
#include "core/error.h"
#include "core/timer.h"
#include "policy/policy_impl.h"
#include "text/prompt.h"
#include "vlm/image_preprocess.h"

namespace sensvla::policy {

namespace fs = std::filesystem;

namespace {

void check_finite(const float* v, size_t n, const std::string& what) {
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) throw_bad_input("observation." + what + "[" + std::to_string(i) + "]: not finite");
}

torch::Tensor image_tensor(const RgbImage& image, const char* name) {
  const auto expected = static_cast<size_t>(std::max<int64_t>(image.height, 0) * std::max<int64_t>(image.width, 0) * 3);
  if (image.height <= 0 || image.width <= 0 || image.pixels.size() != expected) {
    throw_bad_input(std::string("observation.") + name + ": " + std::to_string(image.pixels.size()) + " bytes for " +
                    std::to_string(image.height) + "x" + std::to_string(image.width) +
                    ", expected height*width*3 with positive sides");
  }
  return torch::from_blob(const_cast<uint8_t*>(image.pixels.data()), {image.height, image.width, 3}, torch::kUInt8);
}

text::ViewGrid view_grid(const vlm::Grid& g) { return {g[0], g[1], g[2]}; }

}  // namespace

ModelInput Policy::Impl::inputs(const Observation& obs, StageTimes& timers) {
  auto scope = timers.scope("preprocess");
  const auto& c = state.config;
  const auto& vc = model->vlm->config;
  std::vector<torch::Tensor> views;
  if (obs.front) views.push_back(image_tensor(*obs.front, "front"));
  if (obs.rear) views.push_back(image_tensor(*obs.rear, "rear"));
  ModelInput in;
  std::optional<text::ViewGrid> front, rear;
  if (!views.empty()) {
    auto pre = vlm::preprocess_views(views, vc.image, c.vlm.image_max_pixels);
    in.vlm.pixel_values = pre.pixel_values.to(device);
    in.vlm.grids = pre.grids;
    size_t next = 0;
    if (obs.front) front = view_grid(pre.grids[next++]);
    if (obs.rear) rear = view_grid(pre.grids[next++]);
  }
  auto prompt = text::build_vla_prompt(*tokenizer, obs.prompt, front, rear, {vc.vision.spatial_merge_size});
  in.vlm.ids = {std::vector<int64_t>(prompt.ids.begin(), prompt.ids.end())};

  check_finite(obs.state.data(), obs.state.size(), "state");
  std::array<float, kStateDim> s = obs.state;
  normalize(state.stats.state, s.data(), 1);
  in.vlm.state = torch::from_blob(s.data(), {1, kStateDim}, torch::kFloat32).clone().to(device);

  const auto length = static_cast<size_t>(c.data.history_length);
  if (obs.history.size() != length) {
    throw_bad_input("observation.history: " + std::to_string(obs.history.size()) + " states, expected " +
                    std::to_string(length));
  }
  std::vector<float> h(length * kStateDim);
  for (size_t i = 0; i < length; ++i)
    std::copy(obs.history[i].begin(), obs.history[i].end(), h.begin() + i * kStateDim);
  check_finite(h.data(), h.size(), "history");
  normalize(state.stats.state, h.data(), static_cast<int64_t>(length));
  in.history =
      torch::from_blob(h.data(), {1, static_cast<int64_t>(length), kStateDim}, torch::kFloat32).clone().to(device);

  if (model->kind == ModelKind::SensVLA) {  // the baseline never reads the cloud
    if (obs.points.size() % 5 != 0) {
      throw_bad_input("observation.points: " + std::to_string(obs.points.size()) +
                      " floats, expected a multiple of 5 (x, y, z, intensity, time lag)");
    }
    const auto n = static_cast<int64_t>(obs.points.size() / 5);
    in.points = torch::from_blob(const_cast<float*>(obs.points.data()), {n, 5}, torch::kFloat32).clone().to(device);
    in.point_batch = torch::zeros({n}, torch::TensorOptions(device).dtype(torch::kInt64));
  }
  return in;
}

FlowGuidance Policy::Impl::flow_guidance(const Guidance& g) const {
  const int64_t a = state.config.data.chunk_length;
  if (g.prefix_steps < 0 || g.prefix_steps > a)
    throw_bad_input("guidance.prefix_steps: " + std::to_string(g.prefix_steps) + ", expected 0.." + std::to_string(a));
  if (g.soft_steps < 0) throw_bad_input("guidance.soft_steps: " + std::to_string(g.soft_steps) + ", expected >= 0");
  if (!std::isfinite(g.beta) || g.beta <= 0)
    throw_bad_input("guidance.beta: " + std::to_string(g.beta) + ", expected a finite value > 0");
  const size_t lo = static_cast<size_t>(g.prefix_steps) * kActionDim;
  const size_t hi = static_cast<size_t>(g.prefix_steps + g.soft_steps) * kActionDim;
  if (g.prefix.size() % kActionDim != 0 || g.prefix.size() < lo || g.prefix.size() > hi) {
    throw_bad_input("guidance.prefix: " + std::to_string(g.prefix.size()) + " floats, expected prefix_steps x 6 = " +
                    std::to_string(lo) + " (up to " + std::to_string(hi) + " with the soft steps' targets)");
  }
  for (size_t i = 0; i < g.prefix.size(); ++i)
    if (!std::isfinite(g.prefix[i])) throw_bad_input("guidance.prefix[" + std::to_string(i) + "]: not finite");
  // The output's de-normalisation, inverted; rows past the given ones hold the last.
  const auto rows = static_cast<int64_t>(g.prefix.size() / kActionDim);
  std::vector<float> z(g.prefix);
  normalize(state.stats.action, z.data(), rows);
  auto target = torch::zeros({1, a, kActionDim}, torch::kFloat32);
  auto given = torch::from_blob(z.data(), {rows, kActionDim}, torch::kFloat32);
  const int64_t reach = std::min<int64_t>(a, g.prefix_steps + g.soft_steps);
  target[0].narrow(0, 0, rows).copy_(given);
  if (reach > rows) target[0].narrow(0, rows, reach - rows).copy_(given[rows - 1].expand({reach - rows, kActionDim}));
  return {target.to(device), guidance_weights(a, g.prefix_steps, g.soft_steps).to(device), g.beta};
}

ActionChunk Policy::Impl::act(const Observation& obs, const Ablation& ablation, const Guidance* guidance) {
  std::lock_guard<std::mutex> lock(mutex);
  // The guided solve takes a vector-Jacobian product of the expert, which
  // InferenceMode rules out; the unguided path keeps it.
  std::optional<c10::InferenceMode> inference;
  std::optional<torch::NoGradGuard> no_grad;
  if (guidance)
    no_grad.emplace();
  else
    inference.emplace();
  std::optional<FlowGuidance> flow;
  if (guidance) flow = flow_guidance(*guidance);  // validated before any work
  StageTimes timers;
  ModelInput in = inputs(obs, timers);
  apply_ablation(in, ablation, model->vlm->config);
  auto z = flow ? model->sample(in, noise, *flow, &timers) : model->sample(in, noise, &timers);  // [1, A, 6]
  ActionChunk chunk;
  {
    auto scope = timers.scope("postprocess");
    auto cpu = z.to(torch::kCPU, torch::kFloat32).contiguous();
    chunk.steps = cpu.size(1);
    chunk.values.assign(cpu.data_ptr<float>(), cpu.data_ptr<float>() + cpu.numel());
    denormalize(state.stats.action, chunk.values.data(), chunk.steps);
  }
  stages = std::move(timers);
  return chunk;
}

Policy Policy::load(const std::string& checkpoint_dir, const std::string& device_name) {
  auto impl = std::make_unique<Impl>();
  impl->device = sensvla::parse_device(device_name, "device");
  impl->state = read_policy_state(checkpoint_dir);
  const std::string tokenizer_path = (fs::path(impl->state.vlm_dir) / "tokenizer.json").string();
  if (!fs::exists(tokenizer_path)) throw_bad_input(tokenizer_path + ": missing (the VLM checkpoint's tokenizer)");
  impl->tokenizer = text::Tokenizer::load(tokenizer_path);
  impl->model = load_policy_model(impl->state, impl->device);
  impl->model->eval();
  const auto& c = impl->state.config;
  auto gen = at::detail::createCPUGenerator(static_cast<uint64_t>(c.flow.noise_seed));
  impl->noise =
      at::normal(0.0, 1.0, {1, c.data.chunk_length, kActionDim}, gen, torch::TensorOptions().dtype(torch::kFloat32))
          .to(impl->device);
  return Policy(std::move(impl));
}

Policy::Policy(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Policy::Policy(Policy&&) noexcept = default;
Policy& Policy::operator=(Policy&&) noexcept = default;
Policy::~Policy() = default;

ActionChunk Policy::act(const Observation& observation) { return impl_->act(observation, Ablation{}); }
ActionChunk Policy::act(const Observation& observation, const Ablation& ablation) {
  return impl_->act(observation, ablation);
}
ActionChunk Policy::act(const Observation& observation, const Ablation& ablation, const Guidance& guidance) {
  if (guidance.prefix_steps == 0) return impl_->act(observation, ablation);
  return impl_->act(observation, ablation, &guidance);
}
const Config& Policy::config() const { return impl_->state.config; }
const NormStats& Policy::stats() const { return impl_->state.stats; }
bool Policy::uses_lidar() const { return impl_->model->kind == ModelKind::SensVLA; }
std::vector<std::pair<std::string, double>> Policy::last_stage_ms() const {
  std::vector<std::pair<std::string, double>> ms;
  for (const auto& [name, stat] : impl_->stages.stages()) ms.emplace_back(name, stat.total * 1e3);
  return ms;
}

}  // namespace sensvla::policy
