// The one weight-name table of the Qwen3-VL backbone and the strict loader
// that fills a module from a checkpoint through it.
//
// Every name in the table is a safetensors key of the Hugging Face
// checkpoint and, because modules are registered under the same names, the
// path of a parameter of the Qwen3VL module: loading is a lookup. The table
// covers only the decoder blocks that are kept; tensors of dropped blocks
// are recognised by name and never opened, so a truncated model never reads
// their bytes (nor, in a sharded checkpoint, a shard holding only them).
#pragma once

#include <torch/nn/module.h>
#include <torch/types.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/safetensors.h"
#include "vlm/qwen3vl_config.h"

namespace sensvla::vlm {

struct WeightEntry {
  std::string name;
  std::vector<int64_t> shape;
  bool optional = false;  // absent is fine
  bool load = true;       // false: checked if present, never materialised
};

// Vision tower, decoder blocks 0 .. n_layers - 1, final norm, embeddings;
// with `lm_head`, an untied checkpoint's lm_head.weight is required and loaded.
std::vector<WeightEntry> qwen3vl_weight_table(const Qwen3VLConfig& config, int64_t n_layers, bool lm_head = false);

// True for "model.language_model.layers.{i}.*" with i >= n_layers.
bool is_dropped_layer(const std::string& name, int64_t n_layers);

struct LoadReport {
  int64_t tensors = 0;              // loaded
  uint64_t bytes = 0;               // their size in the checkpoint
  std::vector<std::string> unused;  // in the checkpoint, not in the table, not dropped
  std::vector<std::string> absent_optional;
  int64_t dropped = 0;  // tensors of dropped blocks (not opened)
};

// Fills every table entry of `module` from `checkpoint`, converting to
// `dtype` on `device`; on CPU in the stored dtype the parameter aliases the
// mapped file (no copy; copy-on-write if ever modified). Strict: a missing
// required tensor, a shape different from the table's or a non-float dtype
// is a BadInput naming the key with the expected and found value. Module
// parameters outside the table must satisfy `owned_elsewhere` (adapters,
// the state MLP), otherwise it is an internal error: table and module
// disagree.
LoadReport load_weights(torch::nn::Module& module, const Checkpoint& checkpoint, const std::vector<WeightEntry>& table,
                        int64_t n_layers, torch::Dtype dtype, const torch::Device& device,
                        const std::function<bool(const std::string&)>& owned_elsewhere);

std::string shape_string(const std::vector<int64_t>& shape);

}  // namespace sensvla::vlm
