// The Qwen3-VL weight table (qwen3-vl.md "Weight names") and the strict
// loader. Shapes are derived from the config, so a checkpoint that
// disagrees with its own config.json is caught here, before any forward.
#include "vlm/weights.h"

#include <set>

#include "core/error.h"

namespace sensvla::vlm {
namespace {

const std::string kText = "model.language_model.";
const std::string kVision = "model.visual.";

void add_merger(std::vector<WeightEntry>& t, const std::string& p, const VisionConfig& v, bool postshuffle) {
  int64_t merged = v.hidden_size * v.merge_unit();
  int64_t norm = postshuffle ? merged : v.hidden_size;
  t.push_back({p + "norm.weight", {norm}});
  t.push_back({p + "norm.bias", {norm}});
  t.push_back({p + "linear_fc1.weight", {merged, merged}});
  t.push_back({p + "linear_fc1.bias", {merged}});
  t.push_back({p + "linear_fc2.weight", {v.out_hidden_size, merged}});
  t.push_back({p + "linear_fc2.bias", {v.out_hidden_size}});
}

void add_vision(std::vector<WeightEntry>& t, const VisionConfig& v) {
  int64_t d = v.hidden_size, i = v.intermediate_size;
  t.push_back(
      {kVision + "patch_embed.proj.weight", {d, v.in_channels, v.temporal_patch_size, v.patch_size, v.patch_size}});
  t.push_back({kVision + "patch_embed.proj.bias", {d}});
  t.push_back({kVision + "pos_embed.weight", {v.num_position_embeddings, d}});
  for (int64_t b = 0; b < v.depth; ++b) {
    std::string p = kVision + "blocks." + std::to_string(b) + ".";
    for (const char* norm : {"norm1", "norm2"}) {
      t.push_back({p + norm + ".weight", {d}});
      t.push_back({p + norm + ".bias", {d}});
    }
    t.push_back({p + "attn.qkv.weight", {3 * d, d}});
    t.push_back({p + "attn.qkv.bias", {3 * d}});
    t.push_back({p + "attn.proj.weight", {d, d}});
    t.push_back({p + "attn.proj.bias", {d}});
    t.push_back({p + "mlp.linear_fc1.weight", {i, d}});
    t.push_back({p + "mlp.linear_fc1.bias", {i}});
    t.push_back({p + "mlp.linear_fc2.weight", {d, i}});
    t.push_back({p + "mlp.linear_fc2.bias", {d}});
  }
  add_merger(t, kVision + "merger.", v, false);
  for (size_t k = 0; k < v.deepstack_visual_indexes.size(); ++k)
    add_merger(t, kVision + "deepstack_merger_list." + std::to_string(k) + ".", v, true);
}

void add_text(std::vector<WeightEntry>& t, const TextConfig& c, int64_t n_layers, bool tied, bool lm_head) {
  int64_t d = c.hidden_size, q = c.num_attention_heads * c.head_dim, kv = c.num_key_value_heads * c.head_dim;
  t.push_back({kText + "embed_tokens.weight", {c.vocab_size, d}});
  for (int64_t l = 0; l < n_layers; ++l) {
    std::string p = kText + "layers." + std::to_string(l) + ".";
    t.push_back({p + "input_layernorm.weight", {d}});
    t.push_back({p + "post_attention_layernorm.weight", {d}});
    t.push_back({p + "self_attn.q_proj.weight", {q, d}});
    t.push_back({p + "self_attn.k_proj.weight", {kv, d}});
    t.push_back({p + "self_attn.v_proj.weight", {kv, d}});
    t.push_back({p + "self_attn.o_proj.weight", {d, q}});
    t.push_back({p + "self_attn.q_norm.weight", {c.head_dim}});
    t.push_back({p + "self_attn.k_norm.weight", {c.head_dim}});
    t.push_back({p + "mlp.gate_proj.weight", {c.intermediate_size, d}});
    t.push_back({p + "mlp.up_proj.weight", {c.intermediate_size, d}});
    t.push_back({p + "mlp.down_proj.weight", {d, c.intermediate_size}});
  }
  t.push_back({kText + "norm.weight", {d}});
  // Tied (tie_word_embeddings): lm_head falls back to embed_tokens and is
  // usually not stored; a stored copy is ignored, as transformers ties it.
  // Untied: lm_head.weight is required and loaded only for logits (the
  // backbone returns hidden states); otherwise its shape is still checked
  // and its bytes never read.
  bool own = lm_head && !tied;
  t.push_back({"lm_head.weight", {c.vocab_size, d}, /*optional=*/!own, /*load=*/own});
}

bool is_float(DType d) { return d == DType::F32 || d == DType::F16 || d == DType::BF16; }

}  // namespace

std::string shape_string(const std::vector<int64_t>& shape) {
  std::string s = "[";
  for (size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

std::vector<WeightEntry> qwen3vl_weight_table(const Qwen3VLConfig& config, int64_t n_layers, bool lm_head) {
  std::vector<WeightEntry> table;
  add_vision(table, config.vision);
  add_text(table, config.text, n_layers, config.tie_word_embeddings, lm_head);
  return table;
}

bool is_dropped_layer(const std::string& name, int64_t n_layers) {
  const std::string prefix = kText + "layers.";
  if (name.rfind(prefix, 0) != 0) return false;
  size_t end = prefix.size();
  while (end < name.size() && std::isdigit(static_cast<unsigned char>(name[end]))) ++end;
  if (end == prefix.size()) return false;
  return std::stoll(name.substr(prefix.size(), end - prefix.size())) >= n_layers;
}

LoadReport load_weights(torch::nn::Module& module, const Checkpoint& ckpt, const std::vector<WeightEntry>& table,
                        int64_t n_layers, torch::Dtype dtype, const torch::Device& device,
                        const std::function<bool(const std::string&)>& owned_elsewhere) {
  auto params = module.named_parameters(true);
  std::set<std::string> in_table;
  for (const auto& e : table) {
    in_table.insert(e.name);
    if (e.load && !params.contains(e.name))
      throw_internal("weight table entry '" + e.name + "' has no module parameter");
  }
  for (const auto& p : params)
    if (!in_table.count(p.key()) && !owned_elsewhere(p.key()))
      throw_internal("module parameter '" + p.key() + "' is missing from the weight table");

  LoadReport report;
  torch::NoGradGuard no_grad;
  for (const auto& e : table) {
    if (!ckpt.contains(e.name)) {
      if (e.optional) {
        report.absent_optional.push_back(e.name);
        continue;
      }
      throw_bad_input(ckpt.root() + ": tensor '" + e.name + "' is missing (expected shape " + shape_string(e.shape) +
                      ")");
    }
    const TensorInfo& info = ckpt.info(e.name);
    if (info.shape != e.shape)
      throw_bad_input(ckpt.file_of(e.name)->path() + ": tensor '" + e.name + "': expected shape " +
                      shape_string(e.shape) + ", found " + shape_string(info.shape));
    if (!is_float(info.dtype))
      throw_bad_input(ckpt.file_of(e.name)->path() + ": tensor '" + e.name +
                      "': expected dtype BF16, F16 or F32, found " + dtype_name(info.dtype));
    if (!e.load) continue;
    auto src = ckpt.tensor(e.name);
    auto& param = params[e.name];
    if (src.scalar_type() == dtype && device.is_cpu())
      param.set_data(src);
    else
      param.set_data(src.to(device, dtype));
    ++report.tensors;
    report.bytes += info.nbytes();
  }
  for (const auto& name : ckpt.names()) {
    if (in_table.count(name)) continue;
    if (is_dropped_layer(name, n_layers))
      ++report.dropped;
    else
      report.unused.push_back(name);
  }
  return report;
}

}  // namespace sensvla::vlm
