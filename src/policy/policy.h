// The Policy API (SPEC §8): load a checkpoint directory, hand it raw sensor
// data, get the 10 × 6 action chunk in physical units. This is what the
// runtime, the demo and the benchmarks call; training and evaluation use
// PolicyModel (model.h) directly on batches.
//
// act(): images -> Qwen3-VL preprocessing; prompt -> tokenizer (the one in
// the VLM checkpoint directory); state and history -> z-scores with the
// checkpoint's statistics; cloud -> BEV tokens (sensvla only; the baseline
// never reads `points`); then the model's context and the flow solver from
// a fixed noise draw (flow.noise_seed, drawn once at load, so act is a
// deterministic function of the observation); the chunk is de-normalised.
//
// act(obs, ablation, guidance): real-time chunking's guided solve (flow.h),
// for a runtime that switches to every new chunk at once: the chunk's
// first prefix_steps steps are inpainted toward what the current plan
// executes while this one is computed, the following soft_steps decay
// toward its continuation, the rest is free. The prefix is normalised
// with the checkpoint's action statistics, the solve starts from the same
// noise as act(), and each expert evaluation adds one backward through the
// expert (docs/benchmarks.md gives the cost).
//
// Threading: one caller at a time is the contract; calls from several
// threads are serialised by a mutex, never interleaved. Working tensors
// are recreated per call with the same shapes, so the allocator's pools
// stop growing after the first call (measured by the benchmark).
//
// Torch-free header: the runtime links it without including LibTorch.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/config.h"
#include "core/norm_stats.h"
#include "policy/ablation.h"

namespace sensvla::policy {

struct RgbImage {
  int64_t height = 0, width = 0;
  std::vector<uint8_t> pixels;  // [height, width, 3] row-major RGB
};

struct Observation {
  std::optional<RgbImage> front, rear;   // an absent camera is nullopt
  std::vector<float> points;             // [N, 5] row-major: x, y, z, intensity, time lag (s), lidar_front frame
  std::array<float, kStateDim> state{};  // s(t0), physical units, SPEC §1 order
  std::vector<std::array<float, kStateDim>> history;  // the L states before t0, oldest first
  std::string prompt;                                 // the task text
};

struct ActionChunk {
  int64_t steps = 0;
  std::vector<float> values;  // [steps, 6] physical units, SPEC §1 order
  float at(int64_t step, int component) const { return values[static_cast<size_t>(step * kActionDim + component)]; }
};

// prefix_steps == 0: the unguided act(), bit for bit (the other fields are
// not read). Otherwise `prefix` holds n rows of 6 with prefix_steps <= n <=
// prefix_steps + soft_steps: the frozen steps' targets, then optionally the
// plan's continuation as the soft steps' targets; soft steps past the given
// rows target the last row (the plan held: the runtime's request carries
// only the frozen steps). Anything else, a non-finite value, prefix_steps
// past the chunk or beta <= 0 is BadInput naming the field.
struct Guidance {
  int prefix_steps = 0;  // d = ceil(latency / step time): steps executed before the chunk arrives
  // 2 steps (400 ms): the paper's soft region covers the whole overlap with
  // the previous chunk, but our target past the frozen steps is usually the
  // held plan, which a short region keeps from steering the chunk's later
  // steps; the weights are 0.37 and 0.08 (flow.h).
  int soft_steps = 2;
  std::vector<float> prefix;  // [n, 6] physical units, SPEC §1 order; row k is the action for t0 + k·S
  // The paper's clip, β = 5. On the tiny random model (10 midpoint steps)
  // it leaves the frozen steps 0.09 z from the prefix (5.0 z unguided);
  // β = 20 gives 0.013 z, β = 200 overshoots to 0.38 z: the clip is what
  // keeps the solve stable where the unclipped weight diverges (t -> 0, 1).
  double beta = 5.0;
};

class Policy {
 public:
  // device: "cpu", "cuda" or "cuda:N". BadInput for an unusable directory.
  static Policy load(const std::string& checkpoint_dir, const std::string& device = "cpu");
  Policy(Policy&&) noexcept;
  Policy& operator=(Policy&&) noexcept;
  ~Policy();

  ActionChunk act(const Observation& observation);
  // The same with a modality mask (the robustness ablations).
  ActionChunk act(const Observation& observation, const Ablation& ablation);
  // The same with real-time chunking's guidance (see Guidance).
  ActionChunk act(const Observation& observation, const Ablation& ablation, const Guidance& guidance);

  const Config& config() const;
  const NormStats& stats() const;
  bool uses_lidar() const;
  // Wall time in ms of each stage of the last act(), in order: preprocess,
  // vlm, history, bev (sensvla), expert, postprocess.
  std::vector<std::pair<std::string, double>> last_stage_ms() const;

  struct Impl;
  Impl& impl() { return *impl_; }  // for benchmarks and tests that time or probe the model

 private:
  explicit Policy(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace sensvla::policy
