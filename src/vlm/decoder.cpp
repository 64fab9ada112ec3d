// Text decoder forward. Follows the layer recipe of qwen3-vl.md step by
// step; the attention itself goes through compat::attention (fused SDPA on
// LibTorch 2.x, the plain float32 softmax on 1.13).
#include "vlm/decoder.h"

#include <cmath>

#include "core/torch_compat.h"

namespace sensvla::vlm {

torch::Tensor mrope_slot_axes(int64_t n_freqs, const std::vector<int64_t>& section) {
  TORCH_CHECK(section.size() == 3, "mrope_section needs 3 entries");
  auto axes = torch::zeros({n_freqs}, torch::kInt64);
  auto a = axes.accessor<int64_t, 1>();
  for (int64_t j = 0; j < n_freqs; ++j) {
    if (j % 3 == 1 && j < 3 * section[1])
      a[j] = 1;
    else if (j % 3 == 2 && j < 3 * section[2])
      a[j] = 2;
  }
  return axes;
}

torch::Tensor rope_inv_freq(int64_t head_dim, double theta, const torch::Device& device) {
  auto exponent = torch::arange(0, head_dim, 2, torch::kInt64).to(torch::kFloat32) / static_cast<double>(head_dim);
  return (1.0 / torch::pow(theta, exponent)).to(device);
}

std::pair<torch::Tensor, torch::Tensor> mrope_cos_sin(const torch::Tensor& position_ids, const torch::Tensor& inv_freq,
                                                      const torch::Tensor& slot_axes) {
  TORCH_CHECK(position_ids.dim() == 3 && position_ids.size(0) == 3, "position_ids: expected [3, B, T], found ",
              position_ids.sizes());
  // freqs[a, b, t, j] = pos[a, b, t] * inv_freq[j], then slot j keeps axis slot_axes[j].
  auto freqs = position_ids.to(torch::kFloat32).unsqueeze(-1) * inv_freq.to(torch::kFloat32);  // [3, B, T, F]
  auto axes = slot_axes.to(freqs.device()).view({1, 1, 1, -1}).expand({1, freqs.size(1), freqs.size(2), -1});
  auto f = freqs.gather(0, axes).squeeze(0);  // [B, T, F]
  auto emb = torch::cat({f, f}, -1);          // [B, T, Dh]
  return {emb.cos(), emb.sin()};
}

torch::Tensor rotate_half(const torch::Tensor& x) {
  int64_t half = x.size(-1) / 2;
  return torch::cat({-x.narrow(-1, half, half), x.narrow(-1, 0, half)}, -1);
}

torch::Tensor causal_padding_mask(const torch::Tensor& attention_mask) {
  TORCH_CHECK(attention_mask.dim() == 2 && attention_mask.scalar_type() == torch::kBool,
              "attention_mask: expected [B, T] bool");
  int64_t t = attention_mask.size(1);
  auto opts = attention_mask.options();
  auto causal = torch::ones({t, t}, opts).tril();
  auto diag = torch::eye(t, opts);
  auto keys = attention_mask.view({-1, 1, 1, t});
  return causal.logical_and(keys.logical_or(diag));  // [B, 1, T, T]
}

TextAttentionImpl::TextAttentionImpl(const TextConfig& c, const torch::TensorOptions& o)
    : heads(c.num_attention_heads), kv_heads(c.num_key_value_heads), head_dim(c.head_dim) {
  q_proj = register_module("q_proj", LoraLinear(c.hidden_size, heads * head_dim, o));
  k_proj = register_module("k_proj", LoraLinear(c.hidden_size, kv_heads * head_dim, o));
  v_proj = register_module("v_proj", LoraLinear(c.hidden_size, kv_heads * head_dim, o));
  o_proj = register_module("o_proj", LoraLinear(heads * head_dim, c.hidden_size, o));
  q_norm = register_module("q_norm", RMSNorm(head_dim, c.rms_norm_eps, o));
  k_norm = register_module("k_norm", RMSNorm(head_dim, c.rms_norm_eps, o));
}

torch::Tensor TextAttentionImpl::forward(const torch::Tensor& x, const torch::Tensor& cos, const torch::Tensor& sin,
                                         const torch::Tensor& mask) {
  int64_t b = x.size(0), t = x.size(1);
  // QK-norm acts per head, before the rotation.
  auto q = q_norm(q_proj(x).view({b, t, heads, head_dim})).transpose(1, 2);     // [B, H, T, Dh]
  auto k = k_norm(k_proj(x).view({b, t, kv_heads, head_dim})).transpose(1, 2);  // [B, KV, T, Dh]
  auto v = v_proj(x).view({b, t, kv_heads, head_dim}).transpose(1, 2);          // [B, KV, T, Dh]
  auto c = cos.unsqueeze(1), s = sin.unsqueeze(1);                              // [B, 1, T, Dh]
  q = q * c + rotate_half(q) * s;
  k = k * c + rotate_half(k) * s;
  // GQA: KV head i serves query heads i·g .. i·g + g - 1 (consecutive).
  int64_t g = heads / kv_heads;
  k = k.unsqueeze(2).expand({b, kv_heads, g, t, head_dim}).reshape({b, heads, t, head_dim});
  v = v.unsqueeze(2).expand({b, kv_heads, g, t, head_dim}).reshape({b, heads, t, head_dim});
  double scale = std::pow(static_cast<double>(head_dim), -0.5);  // head_dim**-0.5, as transformers
  torch::Tensor out = mask.defined() ? compat::attention(q, k, v, mask, false, scale)
                                     : compat::attention(q, k, v, std::nullopt, true, scale);
  return o_proj(out.transpose(1, 2).reshape({b, t, heads * head_dim}));
}

TextMlpImpl::TextMlpImpl(const TextConfig& c, const torch::TensorOptions& o) {
  gate_proj = register_module("gate_proj", LoraLinear(c.hidden_size, c.intermediate_size, o));
  up_proj = register_module("up_proj", LoraLinear(c.hidden_size, c.intermediate_size, o));
  down_proj = register_module("down_proj", LoraLinear(c.intermediate_size, c.hidden_size, o));
}

torch::Tensor TextMlpImpl::forward(const torch::Tensor& x) { return down_proj(torch::silu(gate_proj(x)) * up_proj(x)); }

DecoderLayerImpl::DecoderLayerImpl(const TextConfig& c, const torch::TensorOptions& o) {
  input_layernorm = register_module("input_layernorm", RMSNorm(c.hidden_size, c.rms_norm_eps, o));
  self_attn = register_module("self_attn", TextAttention(c, o));
  post_attention_layernorm = register_module("post_attention_layernorm", RMSNorm(c.hidden_size, c.rms_norm_eps, o));
  mlp = register_module("mlp", TextMlp(c, o));
}

torch::Tensor DecoderLayerImpl::forward(const torch::Tensor& h, const torch::Tensor& cos, const torch::Tensor& sin,
                                        const torch::Tensor& mask) {
  auto x = h + self_attn(input_layernorm(h), cos, sin, mask);
  return x + mlp(post_attention_layernorm(x));
}

TextModelImpl::TextModelImpl(const TextConfig& c, int64_t n_layers, const torch::TensorOptions& o) : config(c) {
  TORCH_CHECK(n_layers >= 1 && n_layers <= c.num_hidden_layers, "n_layers must be in [1, ", c.num_hidden_layers,
              "], found ", n_layers);
  embed_tokens = register_module("embed_tokens", Embedding(c.vocab_size, c.hidden_size, o));
  layers = register_module("layers", torch::nn::ModuleList());
  for (int64_t i = 0; i < n_layers; ++i) layers->push_back(DecoderLayer(c, o));
  norm = register_module("norm", RMSNorm(c.hidden_size, c.rms_norm_eps, o));
  inv_freq = rope_inv_freq(c.head_dim, c.rope_theta, o.device());
  slot_axes = mrope_slot_axes(c.head_dim / 2, c.mrope_section);
}

torch::Tensor TextModelImpl::forward(const torch::Tensor& inputs_embeds, const torch::Tensor& position_ids,
                                     const torch::Tensor& attention_mask, const torch::Tensor& visual_mask,
                                     const std::vector<torch::Tensor>& deepstack,
                                     std::vector<torch::Tensor>* hidden_states) {
  TORCH_CHECK(inputs_embeds.dim() == 3 && inputs_embeds.size(2) == config.hidden_size,
              "inputs_embeds: expected [B, T, ", config.hidden_size, "], found ", inputs_embeds.sizes());
  int64_t b = inputs_embeds.size(0), t = inputs_embeds.size(1), d = config.hidden_size;
  TORCH_CHECK(position_ids.sizes() == torch::IntArrayRef({3, b, t}), "position_ids: expected [3, ", b, ", ", t,
              "], found ", position_ids.sizes());
  auto [cos, sin] = mrope_cos_sin(position_ids, inv_freq, slot_axes);
  cos = cos.to(inputs_embeds.scalar_type());
  sin = sin.to(inputs_embeds.scalar_type());
  torch::Tensor mask = attention_mask.defined() ? causal_padding_mask(attention_mask) : torch::Tensor();

  torch::Tensor visual_index;  // [Nv] rows of the flattened [B·T, D] hidden states
  if (!deepstack.empty()) visual_index = visual_mask.reshape({-1}).nonzero().squeeze(1);
  auto h = inputs_embeds;
  if (hidden_states) hidden_states->push_back(h);
  for (size_t i = 0; i < layers->size(); ++i) {
    h = layers[i]->as<DecoderLayer>()->forward(h, cos, sin, mask);
    // transformers records a layer's output before the DeepStack addition.
    if (hidden_states && i + 1 < layers->size()) hidden_states->push_back(h);
    // Features beyond the kept layers are dropped, as transformers does
    // with fewer layers than taps.
    if (i < deepstack.size()) {
      TORCH_CHECK(deepstack[i].size(0) == visual_index.size(0), "deepstack[", i, "]: expected ", visual_index.size(0),
                  " rows (visual tokens), found ", deepstack[i].size(0));
      h = h.reshape({b * t, d}).index_add(0, visual_index, deepstack[i].to(h.scalar_type())).view({b, t, d});
    }
  }
  h = norm(h);
  if (hidden_states) hidden_states->push_back(h);
  return h;
}

}  // namespace sensvla::vlm
