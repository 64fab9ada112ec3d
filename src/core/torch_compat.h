// The one place where LibTorch 1.13 (Debian, CPU) and 2.x (GPU machines)
// differ for this project. Code elsewhere calls compat:: and never checks
// TORCH_VERSION_* itself.
#pragma once

#include <optional>

#include <torch/torch.h>
#include <torch/version.h>

#if TORCH_VERSION_MAJOR >= 2
#define SENSVLA_TORCH2 1
#else
#define SENSVLA_TORCH2 0
#endif

namespace sensvla::compat {

constexpr bool kHasFusedAttention = SENSVLA_TORCH2;

// Reference attention: softmax(q k^T * scale + mask) v in float32
// accumulation. Shapes: q [B, H, Tq, Dh], k/v [B, H, Tk, Dh]; mask is
// boolean (true = attend) or additive, broadcastable to [B, H, Tq, Tk].
// Kept beside the fused path as its algorithmic reference.
inline torch::Tensor plain_attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                                     const std::optional<torch::Tensor>& mask, bool causal, double scale) {
  auto scores = torch::matmul(q.to(torch::kFloat32), k.to(torch::kFloat32).transpose(-2, -1)) * scale;
  if (causal) {
    int64_t tq = q.size(-2), tk = k.size(-2);
    // Query i sees keys up to i + (tk - tq): the usual alignment for a
    // query block at the end of the key sequence.
    auto allowed = torch::ones({tq, tk}, q.options().dtype(torch::kBool)).tril(tk - tq);
    scores = scores.masked_fill(allowed.logical_not(), -std::numeric_limits<float>::infinity());
  }
  if (mask.has_value()) {
    if (mask->scalar_type() == torch::kBool) {
      scores = scores.masked_fill(mask->logical_not(), -std::numeric_limits<float>::infinity());
    } else {
      scores = scores + mask->to(torch::kFloat32);
    }
  }
  auto probs = torch::softmax(scores, -1);
  // A row with every key masked gives NaN; define it as attending nothing.
  probs = torch::nan_to_num(probs, 0.0);
  return torch::matmul(probs, v.to(torch::kFloat32)).to(q.scalar_type());
}

// Attention through the fused kernel where LibTorch has it
// (flash / memory-efficient on CUDA), the plain path otherwise.
inline torch::Tensor attention(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                               const std::optional<torch::Tensor>& mask, bool causal, double scale) {
#if SENSVLA_TORCH2
  if (!(causal && mask.has_value())) {
    std::optional<torch::Tensor> m = mask;
    if (causal && q.size(-2) != k.size(-2)) return plain_attention(q, k, v, mask, causal, scale);
    return at::scaled_dot_product_attention(q, k, v, m, 0.0, causal, scale);
  }
#endif
  return plain_attention(q, k, v, mask, causal, scale);
}

}  // namespace sensvla::compat
