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
  // Masked scores get the lowest finite float, not -inf: a row whose keys
  // are all masked (a padding query) then has a finite softmax and finite
  // gradients, and is zeroed below so it attends nothing. With -inf its
  // softmax is NaN, and so is every gradient flowing back through it.
  const float lowest = std::numeric_limits<float>::lowest();
  torch::Tensor allowed;  // bool, broadcastable to scores; undefined = everything allowed
  if (causal) {
    int64_t tq = q.size(-2), tk = k.size(-2);
    // Query i sees keys up to i + (tk - tq): the usual alignment for a
    // query block at the end of the key sequence.
    allowed = torch::ones({tq, tk}, q.options().dtype(torch::kBool)).tril(tk - tq);
  }
  if (mask.has_value()) {
    if (mask->scalar_type() == torch::kBool) {
      allowed = allowed.defined() ? allowed.logical_and(*mask) : *mask;
    } else {
      scores = scores + mask->to(torch::kFloat32);
    }
  }
  if (allowed.defined()) scores = scores.masked_fill(allowed.logical_not(), lowest);
  auto probs = torch::softmax(scores, -1);
  // Rows with no allowed key attend nothing.
  if (allowed.defined()) probs = probs * allowed.any(-1, /*keepdim=*/true).to(torch::kFloat32);
  // An additive mask of -inf over a whole row still gives NaN: define it as zero.
  if (mask.has_value() && mask->scalar_type() != torch::kBool) probs = torch::nan_to_num(probs, 0.0);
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
