// The two policies of the paper (SPEC §4): SensVLA (VLM context + state
// history + BEV tokens -> action expert) and Baseline (the same without the
// BEV pathway: every cross-attention reads the VLM context, no lidar is
// loaded, encoded or even looked at). Both are one PolicyModel; `kind`
// decides which modules exist.
//
//   C_vlm = Qwen3VL(views, prompt, state)           [B, Tv, Dv]
//   C     = [context_proj(C_vlm); history(H)]       [B, Tv + Th, W]
//   BEV   = bev_tokenizer(bev_encoder(points))      [B, Tb, W]  (SensVLA)
//   v     = expert(x_t, t | C, BEV)                 [B, A, 6]
//
// Modality masks for the robustness ablations (SPEC §7) act on the inputs:
// `no-cam` removes the views from the prompt (no image tokens at all),
// `no-bev` masks every BEV token, `no-state-hist` masks the history tokens.
// A masked source contributes exactly zero to a cross-attention.
//
// Registered names (= checkpoint keys): vlm.* (frozen base from the VLM
// checkpoint; LoRA adapters and the state MLP are ours), context_proj.*,
// history.*, bev_encoder.* (frozen, from its own directory), bev_tokenizer.*,
// expert.*.
//
// Legend: B batch, L history length, A chunk length, W expert width,
// Dv VLM width, Tv/Th/Tb VLM/history/BEV tokens, N points.
#pragma once

#include <ATen/core/Generator.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/config.h"
#include "core/timer.h"
#include "lidar/bev_tokens.h"
#include "lidar/encoder.h"
#include "lidar/pillars.h"
#include "policy/ablation.h"
#include "policy/expert.h"
#include "policy/flow.h"
#include "policy/history.h"
#include "vlm/model.h"

namespace sensvla::policy {

enum class ModelKind { SensVLA, Baseline };
ModelKind parse_model_kind(const std::string& name);  // "sensvla" | "baseline"
const char* model_kind_name(ModelKind kind);

struct ModelInput {
  vlm::BackboneInput vlm;         // prompt ids (views inside), pixel values, grids, state [B, 20] (z-space)
  torch::Tensor history;          // [B, L, 20] z-space, oldest first
  torch::Tensor history_keep;     // [B, L] bool or undefined: per-step dropout
  torch::Tensor history_present;  // [B] bool or undefined: false masks the history tokens
  torch::Tensor points;           // [N, 5] x, y, z, intensity, time lag (lidar_front); SensVLA only
  torch::Tensor point_batch;      // [N] int64 sample of each point
  torch::Tensor bev_present;      // [B] bool or undefined: false masks the BEV tokens
  torch::Tensor bev_keep;         // [B, Tb] bool or undefined: BEV token dropout (training)
  torch::Tensor bev_map;          // [B, C_B, H, W] the frozen encoder's output computed earlier
                                  // (a cache), or undefined: encode `points`
  int64_t batch() const { return static_cast<int64_t>(vlm.ids.size()); }
};

// Removes every <|vision_start|> ... <|vision_end|> block from the prompts
// and drops the pixel values: the input as if no camera had delivered.
void strip_views(vlm::BackboneInput& input, int64_t vision_start, int64_t vision_end);
void apply_ablation(ModelInput& input, const Ablation& ablation, const vlm::Qwen3VLConfig& vlm_config);

struct PolicyModelImpl : torch::nn::Module {
  // `vlm`: a loaded backbone (LoRA is applied here from config.vlm);
  // `bev_encoder`: the frozen PointPillars encoder (sensvla only), whose
  // lidar grid must be config.lidar.
  PolicyModelImpl(const Config& config, ModelKind kind, vlm::Qwen3VL vlm,
                  lidar::PointPillarsEncoder bev_encoder = nullptr);

  // Everything the expert reads, computed once per observation. `timers`
  // (optional) receives "vlm", "history" and "bev" stage times.
  ExpertContext encode(const ModelInput& input, StageTimes* timers = nullptr);
  // The VLM + history part of encode (no BEV).
  ExpertContext encode_context(const ModelInput& input, StageTimes* timers = nullptr);
  // Flow-matching training loss for z-space actions [B, A, 6].
  torch::Tensor loss(const ModelInput& input, const torch::Tensor& actions,
                     std::optional<at::Generator> generator = std::nullopt);
  // The same for given targets (fixed noise and times).
  torch::Tensor loss(const ModelInput& input, const FlowTargets& targets);
  // The chunk [B, A, 6] in z-space, integrated from `noise` [B, A, 6] with
  // the configured solver; keys/values prepared once ("expert" stage).
  torch::Tensor sample(const ModelInput& input, const torch::Tensor& noise, StageTimes* timers = nullptr);
  torch::Tensor solve(const ExpertContext& context, const torch::Tensor& noise);
  // The same with real-time chunking's guidance (flow.h: guided_field):
  // differentiates the expert, so call it under NoGradGuard, not InferenceMode.
  torch::Tensor sample(const ModelInput& input, const torch::Tensor& noise, const FlowGuidance& guidance,
                       StageTimes* timers = nullptr);
  torch::Tensor solve(const ExpertContext& context, const torch::Tensor& noise, const FlowGuidance& guidance);

  // Parameters stored in the policy's weights file (everything except the
  // frozen VLM base and the frozen BEV encoder), by registered name.
  std::vector<std::pair<std::string, torch::Tensor>> policy_parameters();
  torch::Device device() const { return expert->in_proj->weight.device(); }

  Config config;
  ModelKind kind;
  vlm::Qwen3VL vlm{nullptr};
  torch::nn::Linear context_proj{nullptr};  // [W, Dv]
  StateHistoryEncoder history{nullptr};
  ActionExpert expert{nullptr};
  // sensvla only:
  std::shared_ptr<lidar::Pillariser> pillariser;    // cloud -> pillars on the model's device
  lidar::PointPillarsEncoder bev_encoder{nullptr};  // frozen, BatchNorm in eval
  lidar::BevTokenizer bev_tokenizer{nullptr};       // trainable: B -> [B, Tb, W]
  std::string bev_encoder_dir;                      // where bev_encoder was loaded from
};
TORCH_MODULE(PolicyModel);

// Loads the VLM base from `vlm_dir` (config.vlm.checkpoint when empty) and,
// for sensvla, the frozen BEV encoder from `bev_dir` (lidar/encoder_io.h
// layout), on `device`, and builds the model around them with fresh
// trainable weights (seeded by config.train.seed).
PolicyModel build_policy_model(const Config& config, ModelKind kind, const torch::Device& device,
                               const std::string& vlm_dir = "", const std::string& bev_dir = "");

}  // namespace sensvla::policy
