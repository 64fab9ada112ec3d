// Random Qwen3-VL checkpoints in exactly the Hugging Face layout a user
// downloads (config.json, preprocessor_config.json, model.safetensors or
// shards + model.safetensors.index.json, optionally tokenizer.json), for
// tests, the demo and benchmarks. Every tensor of the weight table, with
// its real name and shape; values are seeded noise scaled so activations
// stay O(1) through the layers (norm weights near 1, linear weights
// N(0, 1/fan_in)), not a trained model.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "vlm/qwen3vl_config.h"

namespace sensvla::vlm {

// Every code path of the 2B model (DeepStack with 3 taps, GQA 4:2, QK-norm,
// interleaved MRoPE with 6/5/5 slots, H·Dh != D, the real vocabulary and
// the real 48×48 position table) at widths that run in milliseconds.
Qwen3VLConfig tiny_qwen3vl_config(int64_t text_layers = 4);
// Qwen3-VL-2B-Instruct's shapes (qwen3-vl.md "Config").
Qwen3VLConfig qwen3vl_2b_config();

struct RandomCheckpointOptions {
  uint64_t seed = 0;
  torch::Dtype dtype = torch::kFloat32;
  int shards = 1;                  // > 1: byte-balanced shards + index
  int64_t split_layers_from = -1;  // >= 0: two shards, the second holding only decoder layers >= this
  std::string tokenizer_json;      // copied to DIR/tokenizer.json when not empty
};

struct RandomCheckpointInfo {
  std::vector<std::string> files;  // safetensors files written
  int64_t tensors = 0;
  uint64_t parameters = 0;
  uint64_t bytes = 0;
};

// Creates DIR if needed; files are written atomically.
RandomCheckpointInfo write_random_checkpoint(const std::string& dir, const Qwen3VLConfig& config,
                                             const RandomCheckpointOptions& options);

}  // namespace sensvla::vlm
