// Writer of random Qwen3-VL checkpoints. Tensors are generated one shard at
// a time, each from its own generator seeded by (seed, table index), so a
// tensor's values do not depend on the sharding and the 2B shape never
// needs more than one shard in memory.
#include "vlm/random_checkpoint.h"

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/safetensors.h"
#include "vlm/weights.h"

namespace sensvla::vlm {
namespace {

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

torch::Tensor random_tensor(const WeightEntry& e, uint64_t seed, torch::Dtype dtype) {
  auto gen = at::detail::createCPUGenerator(seed);
  auto x = torch::randn(e.shape, gen, torch::kFloat32);
  bool norm = ends_with(e.name, "norm.weight") || ends_with(e.name, "norm1.weight") ||
              ends_with(e.name, "norm2.weight") || ends_with(e.name, "layernorm.weight");
  if (norm)
    x = x.mul_(0.1).add_(1.0);  // scales near 1
  else if (ends_with(e.name, ".bias"))
    x = x.mul_(0.02);
  else if (ends_with(e.name, "embed_tokens.weight") || ends_with(e.name, "pos_embed.weight")) {
    // unit-variance rows, like a trained table after its norm
  } else {
    double fan_in = static_cast<double>(x.numel() / x.size(0));
    x = x.mul_(1.0 / std::sqrt(fan_in));
  }
  return x.to(dtype);
}

uint64_t entry_bytes(const WeightEntry& e, torch::Dtype dtype) {
  uint64_t n = 1;
  for (int64_t s : e.shape) n *= static_cast<uint64_t>(s);
  return n * torch::elementSize(dtype);
}

std::string shard_name(int i, int n) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "model-%05d-of-%05d.safetensors", i + 1, n);
  return buf;
}

}  // namespace

Qwen3VLConfig tiny_qwen3vl_config(int64_t text_layers) {
  Qwen3VLConfig c;
  c.text.hidden_size = 64;
  c.text.num_hidden_layers = text_layers;
  c.text.num_attention_heads = 4;
  c.text.num_key_value_heads = 2;
  c.text.head_dim = 32;  // q is 128 wide against a 64-wide residual
  c.text.intermediate_size = 128;
  c.text.vocab_size = 151936;
  c.text.rms_norm_eps = 1e-6;
  c.text.rope_theta = 5e6;
  c.text.mrope_section = {6, 5, 5};  // 16 slots: h on 1, 4, .., 13; w on 2, 5, .., 14
  c.vision.depth = 5;
  c.vision.hidden_size = 32;
  c.vision.num_heads = 2;
  c.vision.intermediate_size = 64;
  c.vision.patch_size = 16;
  c.vision.temporal_patch_size = 2;
  c.vision.spatial_merge_size = 2;
  c.vision.out_hidden_size = 64;
  c.vision.num_position_embeddings = 2304;
  c.vision.deepstack_visual_indexes = {1, 2, 3};
  c.vision.hidden_act = "gelu_pytorch_tanh";
  c.image.min_pixels = 64 * 64;  // small test images stay small
  c.image.max_pixels = 448 * 448;
  c.image.patch_size = 16;
  c.image.temporal_patch_size = 2;
  c.image.merge_size = 2;
  c.image.image_mean = {0.5, 0.5, 0.5};
  c.image.image_std = {0.5, 0.5, 0.5};
  c.tie_word_embeddings = true;  // as Qwen3-VL-2B
  c.torch_dtype = "float32";
  c.validate("tiny preset");
  return c;
}

Qwen3VLConfig qwen3vl_2b_config() {
  Qwen3VLConfig c;
  c.text.hidden_size = 2048;
  c.text.num_hidden_layers = 28;
  c.text.num_attention_heads = 16;
  c.text.num_key_value_heads = 8;
  c.text.head_dim = 128;
  c.text.intermediate_size = 6144;
  c.text.vocab_size = 151936;
  c.text.rms_norm_eps = 1e-6;
  c.text.rope_theta = 5e6;
  c.text.mrope_section = {24, 20, 20};
  c.vision.depth = 24;
  c.vision.hidden_size = 1024;
  c.vision.num_heads = 16;
  c.vision.intermediate_size = 4096;
  c.vision.patch_size = 16;
  c.vision.temporal_patch_size = 2;
  c.vision.spatial_merge_size = 2;
  c.vision.out_hidden_size = 2048;
  c.vision.num_position_embeddings = 2304;
  c.vision.deepstack_visual_indexes = {5, 11, 17};
  c.vision.hidden_act = "gelu_pytorch_tanh";
  c.image.min_pixels = 65536;
  c.image.max_pixels = 16777216;
  c.image.patch_size = 16;
  c.image.temporal_patch_size = 2;
  c.image.merge_size = 2;
  c.image.image_mean = {0.5, 0.5, 0.5};
  c.image.image_std = {0.5, 0.5, 0.5};
  c.tie_word_embeddings = true;
  c.torch_dtype = "bfloat16";
  c.validate("2b preset");
  return c;
}

RandomCheckpointInfo write_random_checkpoint(const std::string& dir, const Qwen3VLConfig& config,
                                             const RandomCheckpointOptions& o) {
  if (o.shards < 1) throw_bad_input("random checkpoint: shards must be >= 1, found " + std::to_string(o.shards));
  std::filesystem::create_directories(dir);
  auto table = qwen3vl_weight_table(config, config.text.num_hidden_layers);
  std::vector<WeightEntry> entries;
  for (const auto& e : table)
    if (!e.optional || !config.tie_word_embeddings) entries.push_back(e);  // lm_head only when untied

  // Assign each entry a shard.
  std::vector<int> shard_of(entries.size(), 0);
  int n_shards = o.shards;
  if (o.split_layers_from >= 0) {
    n_shards = 2;
    for (size_t i = 0; i < entries.size(); ++i) shard_of[i] = is_dropped_layer(entries[i].name, o.split_layers_from);
  } else if (n_shards > 1) {
    uint64_t total = 0, at = 0;
    for (const auto& e : entries) total += entry_bytes(e, o.dtype);
    for (size_t i = 0; i < entries.size(); ++i) {
      shard_of[i] = static_cast<int>(std::min<uint64_t>(n_shards - 1, at * n_shards / std::max<uint64_t>(total, 1)));
      at += entry_bytes(entries[i], o.dtype);
    }
  }

  RandomCheckpointInfo info;
  nlohmann::json weight_map = nlohmann::json::object();
  for (int s = 0; s < n_shards; ++s) {
    std::string file = n_shards == 1 ? "model.safetensors" : shard_name(s, n_shards);
    std::vector<NamedTensor> tensors;
    for (size_t i = 0; i < entries.size(); ++i) {
      if (shard_of[i] != s) continue;
      tensors.push_back({entries[i].name, random_tensor(entries[i], o.seed * 1000003u + i, o.dtype)});
      weight_map[entries[i].name] = file;
      info.parameters += tensors.back().tensor.numel();
      info.bytes += tensors.back().tensor.nbytes();
      ++info.tensors;
    }
    save_safetensors(dir + "/" + file, tensors, {{"format", "pt"}});
    info.files.push_back(dir + "/" + file);
  }
  if (n_shards > 1) {
    nlohmann::json index = {{"metadata", {{"total_size", info.bytes}}}, {"weight_map", weight_map}};
    write_file_atomic(dir + "/model.safetensors.index.json", index.dump(2) + "\n");
  }
  Qwen3VLConfig written = config;
  written.torch_dtype = o.dtype == torch::kBFloat16 ? "bfloat16" : o.dtype == torch::kFloat16 ? "float16" : "float32";
  write_file_atomic(dir + "/config.json", qwen3vl_config_json(written));
  write_file_atomic(dir + "/preprocessor_config.json", qwen3vl_preprocessor_json(written));
  if (!o.tokenizer_json.empty()) {
    if (!std::filesystem::is_regular_file(o.tokenizer_json))
      throw_bad_input(o.tokenizer_json + ": tokenizer.json not found");
    write_file_atomic(dir + "/tokenizer.json", read_file(o.tokenizer_json));
  }
  return info;
}

}  // namespace sensvla::vlm
