// The policy checkpoint directory: what the trainer writes and what
// Policy::load and the evaluator read (docs/policy.md "Checkpoint").
//
//   DIR/state.json            {"format": "sensvla-policy", "version": 1,
//                              "model": "sensvla" | "baseline",
//                              "config": {config_to_json},
//                              "norm_stats": {norm_stats_to_json},
//                              "bev_encoder": "DIR2" (sensvla only), ...}
//   DIR/weights.safetensors   every policy parameter by registered name
//                             (PolicyModel::policy_parameters), and
//                             optionally "ema." + name for its EMA
//
// The VLM base comes from config.vlm.checkpoint, the frozen BEV encoder from
// "bev_encoder"; relative paths are relative to DIR. Other keys of
// state.json (optimizer, scheduler, data position: the trainer's) are kept
// and ignored here. Loading prefers the EMA copy of a weight when present
// (SPEC §6: validation and the saved best checkpoint use the EMA).
// Strict: a missing or mis-shaped tensor, or a key that is neither a
// parameter nor "ema." + a parameter, is a BadInput naming file and key.
#pragma once

#include <torch/types.h>

#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "core/config.h"
#include "core/norm_stats.h"
#include "policy/model.h"

namespace sensvla::policy {

constexpr const char* kStateFile = "state.json";
constexpr const char* kWeightsFile = "weights.safetensors";

struct PolicyState {
  std::string dir;  // the checkpoint directory
  ModelKind kind = ModelKind::SensVLA;
  Config config;
  NormStats stats;
  std::string vlm_dir;          // resolved config.vlm.checkpoint
  std::string bev_encoder_dir;  // resolved "bev_encoder" (sensvla)
  nlohmann::json json;          // the whole state.json
};

// Reads and validates DIR/state.json.
PolicyState read_policy_state(const std::string& dir);

struct SaveOptions {
  std::vector<std::pair<std::string, torch::Tensor>> ema;  // optional EMA, names as policy_parameters()
  std::string bev_encoder_dir;                             // recorded for sensvla models; default: the model's own
  nlohmann::json extra = nlohmann::json::object();         // merged into state.json (trainer state)
};

// Writes weights.safetensors, then state.json (both atomically; state.json
// last, so a directory with state.json is complete). Creates DIR.
void save_policy_checkpoint(PolicyModel& model, const NormStats& stats, const std::string& dir,
                            const SaveOptions& options = {});

// Copies the weights of `path` into the model's policy parameters, EMA
// first when `prefer_ema`. Returns how many were read from "ema." keys.
int64_t load_policy_weights(PolicyModel& model, const std::string& path, bool prefer_ema = true);

// Builds the model described by `state` on `device` and loads its weights.
PolicyModel load_policy_model(const PolicyState& state, const torch::Device& device);

}  // namespace sensvla::policy
