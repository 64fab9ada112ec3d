// The Qwen3 text decoder of Qwen3-VL: RMSNorm, grouped-query attention with
// per-head QK-norm and interleaved MRoPE, SwiGLU MLP, final norm, and the
// DeepStack injection of visual features after the first layers. Module
// names are the checkpoint's below "model.language_model.".
//
// Legend: B batch, T tokens, D hidden, H query heads, KV key/value heads,
// Dh head dim, F = Dh / 2 rotary frequencies, Nv visual tokens in the batch.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <optional>
#include <vector>

#include "vlm/layers.h"
#include "vlm/lora.h"
#include "vlm/qwen3vl_config.h"

namespace sensvla::vlm {

// Axis (0 = t, 1 = h, 2 = w) that frequency slot j reads in interleaved
// MRoPE: h on j % 3 == 1 below 3·section[1], w on j % 3 == 2 below
// 3·section[2], t everywhere else. Returns [F] int64.
torch::Tensor mrope_slot_axes(int64_t n_freqs, const std::vector<int64_t>& section);
// inv_freq[j] = theta^(-2j / Dh), float32 [F].
torch::Tensor rope_inv_freq(int64_t head_dim, double theta, const torch::Device& device);
// position_ids [3, B, T] int64 -> (cos, sin) each [B, T, Dh] float32, with
// emb = cat(f, f) (rotate-half pairing j <-> j + F).
std::pair<torch::Tensor, torch::Tensor> mrope_cos_sin(const torch::Tensor& position_ids, const torch::Tensor& inv_freq,
                                                      const torch::Tensor& slot_axes);
// x [..., Dh] -> cat(-x2, x1)
torch::Tensor rotate_half(const torch::Tensor& x);

struct TextAttentionImpl : torch::nn::Module {
  TextAttentionImpl(const TextConfig& c, const torch::TensorOptions& options);
  // x [B, T, D]; cos/sin [B, T, Dh]; mask [B, 1, T, T] bool (true = attend,
  // causality included) or undefined for plain causal -> [B, T, D]
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& cos, const torch::Tensor& sin,
                        const torch::Tensor& mask);
  int64_t heads, kv_heads, head_dim;
  LoraLinear q_proj{nullptr};  // [H·Dh, D]
  LoraLinear k_proj{nullptr};  // [KV·Dh, D]
  LoraLinear v_proj{nullptr};  // [KV·Dh, D]
  LoraLinear o_proj{nullptr};  // [D, H·Dh]
  RMSNorm q_norm{nullptr};     // [Dh], over each head
  RMSNorm k_norm{nullptr};     // [Dh]
};
TORCH_MODULE(TextAttention);

struct TextMlpImpl : torch::nn::Module {
  TextMlpImpl(const TextConfig& c, const torch::TensorOptions& options);
  // x [B, T, D] -> down(silu(gate(x)) * up(x)) [B, T, D]
  torch::Tensor forward(const torch::Tensor& x);
  LoraLinear gate_proj{nullptr};  // [I, D]
  LoraLinear up_proj{nullptr};    // [I, D]
  LoraLinear down_proj{nullptr};  // [D, I]
};
TORCH_MODULE(TextMlp);

struct DecoderLayerImpl : torch::nn::Module {
  DecoderLayerImpl(const TextConfig& c, const torch::TensorOptions& options);
  // h [B, T, D] -> [B, T, D]
  torch::Tensor forward(const torch::Tensor& h, const torch::Tensor& cos, const torch::Tensor& sin,
                        const torch::Tensor& mask);
  RMSNorm input_layernorm{nullptr};
  TextAttention self_attn{nullptr};
  RMSNorm post_attention_layernorm{nullptr};
  TextMlp mlp{nullptr};
};
TORCH_MODULE(DecoderLayer);

// The decoder, built with only its first `n_layers` blocks.
struct TextModelImpl : torch::nn::Module {
  TextModelImpl(const TextConfig& c, int64_t n_layers, const torch::TensorOptions& options);

  // inputs_embeds [B, T, D]; position_ids [3, B, T] int64; attention_mask
  // [B, T] bool (true = real token; right-padded) or undefined when no row is
  // padded; visual_mask [B, T] bool marking image tokens; deepstack[i]
  // [Nv, D] added at those tokens (row-major over B, T) after layer i (taps
  // beyond the kept layers are ignored, as in transformers).
  // Returns norm(h) after the last kept block [B, T, D]. `hidden_states`,
  // when given, receives transformers' output_hidden_states, n_layers + 1
  // tensors [B, T, D]: the input embeddings, the output of each block but the
  // last *before* its DeepStack addition, and the returned norm(h).
  torch::Tensor forward(const torch::Tensor& inputs_embeds, const torch::Tensor& position_ids,
                        const torch::Tensor& attention_mask, const torch::Tensor& visual_mask,
                        const std::vector<torch::Tensor>& deepstack,
                        std::vector<torch::Tensor>* hidden_states = nullptr);

  TextConfig config;
  Embedding embed_tokens{nullptr};        // [vocab, D]
  torch::nn::ModuleList layers{nullptr};  // n_layers DecoderLayer
  RMSNorm norm{nullptr};                  // [D]
  torch::Tensor inv_freq;                 // [F] float32 (not a checkpoint tensor)
  torch::Tensor slot_axes;                // [F] int64
};
TORCH_MODULE(TextModel);

// Boolean attention mask [B, 1, T, T]: causal and key-valid, with the
// diagonal always allowed so that padded query rows never see an empty set
// (their outputs are masked out downstream; an empty row would be NaN).
torch::Tensor causal_padding_mask(const torch::Tensor& attention_mask);

}  // namespace sensvla::vlm
