// Policy::Impl, shared by policy.cpp and the benchmark harness
// (bench/harness/policy_bench.cpp, which times the model's parts on the
// same inputs act() builds). Not part of the API.
#pragma once

#include <torch/types.h>

#include <memory>
#include <mutex>

#include "core/timer.h"
#include "policy/checkpoint.h"
#include "policy/model.h"
#include "policy/policy.h"
#include "text/tokenizer.h"

namespace sensvla::policy {

struct Policy::Impl {
  PolicyState state;
  torch::Device device = torch::kCPU;
  PolicyModel model{nullptr};
  std::unique_ptr<text::Tokenizer> tokenizer;
  torch::Tensor noise;  // [1, A, 6] fixed draw from flow.noise_seed
  std::mutex mutex;
  StageTimes stages;  // of the last act()

  // The observation as model inputs (validated, normalised, on device);
  // times itself as "preprocess".
  ModelInput inputs(const Observation& obs, StageTimes& timers);
  // guidance == nullptr: unguided (under InferenceMode); otherwise the
  // guided solve (under NoGradGuard: it differentiates the expert).
  ActionChunk act(const Observation& obs, const Ablation& ablation, const Guidance* guidance = nullptr);
  // The validated guidance as z-space target [1, A, 6] and weights [A] on `device`.
  FlowGuidance flow_guidance(const Guidance& guidance) const;
};

}  // namespace sensvla::policy
