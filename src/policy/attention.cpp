// Multi-head attention with a separate key/value projection, on top of
// compat::attention (fused kernels on LibTorch 2.x, plain softmax on 1.13).
#include "policy/attention.h"

#include <cmath>
#include <limits>

#include "core/torch_compat.h"

namespace sensvla::policy {

AttentionImpl::AttentionImpl(int64_t width, int64_t heads_) : heads(heads_), head_dim(width / heads_) {
  TORCH_CHECK(width % heads_ == 0, "attention width ", width, " is not a multiple of heads ", heads_);
  q = register_module("q", torch::nn::Linear(width, width));
  k = register_module("k", torch::nn::Linear(width, width));
  v = register_module("v", torch::nn::Linear(width, width));
  o = register_module("o", torch::nn::Linear(width, width));
}

namespace {
// [B, T, W] -> [B, H, T, Dh]
torch::Tensor split_heads(const torch::Tensor& x, int64_t heads, int64_t head_dim) {
  return x.view({x.size(0), x.size(1), heads, head_dim}).transpose(1, 2);
}
}  // namespace

KeyValue AttentionImpl::project(const torch::Tensor& source, const torch::Tensor& mask) {
  TORCH_CHECK(source.dim() == 3, "attention source: expected [B, Tk, W], found ", source.sizes());
  TORCH_CHECK(!mask.defined() || (mask.dim() == 2 && mask.size(0) == source.size(0) && mask.size(1) == source.size(1)),
              "attention key mask: expected [", source.size(0), ", ", source.size(1), "], found ", mask.sizes());
  return {split_heads(k->forward(source), heads, head_dim), split_heads(v->forward(source), heads, head_dim),
          mask.defined() ? mask.to(torch::kBool) : mask};
}

torch::Tensor AttentionImpl::attend(const torch::Tensor& x, const KeyValue& kv, bool causal) {
  TORCH_CHECK(x.dim() == 3 && x.size(0) == kv.k.size(0), "attention query: expected [", kv.k.size(0),
              ", Tq, W], found ", x.sizes());
  const int64_t b = x.size(0), tq = x.size(1);
  auto qh = split_heads(q->forward(x), heads, head_dim);
  std::optional<torch::Tensor> mask;
  torch::Tensor any_valid;  // [B, 1, 1] float: 0 where a sample has no valid key
  if (kv.mask.defined()) {
    auto valid = kv.mask.any(1);  // [B]
    // Rows without any valid key attend everything (finite) and are zeroed below.
    auto safe = kv.mask.logical_or(valid.logical_not().unsqueeze(1));
    mask = safe.view({b, 1, 1, -1});
    any_valid = valid.to(x.scalar_type()).view({b, 1, 1});
  }
  auto out = compat::attention(qh, kv.k, kv.v, mask, causal, 1.0 / std::sqrt(static_cast<double>(head_dim)));
  out = o->forward(out.transpose(1, 2).reshape({b, tq, heads * head_dim}));
  return any_valid.defined() ? out * any_valid : out;
}

torch::Tensor AttentionImpl::weights(const torch::Tensor& x, const KeyValue& kv) {
  TORCH_CHECK(x.dim() == 3 && x.size(0) == kv.k.size(0), "attention query: expected [", kv.k.size(0),
              ", Tq, W], found ", x.sizes());
  auto qh = split_heads(q->forward(x), heads, head_dim).to(torch::kFloat32);           // [B, H, Tq, Dh]
  auto scores = torch::matmul(qh, kv.k.to(torch::kFloat32).transpose(-2, -1)) /        // [B, H, Tq, Tk]
                std::sqrt(static_cast<double>(head_dim));
  if (!kv.mask.defined()) return torch::softmax(scores, -1);
  auto allowed = kv.mask.view({x.size(0), 1, 1, -1});
  auto probs = torch::softmax(scores.masked_fill(allowed.logical_not(), std::numeric_limits<float>::lowest()), -1);
  return probs * kv.mask.any(1).to(torch::kFloat32).view({x.size(0), 1, 1, 1});
}

FeedForwardImpl::FeedForwardImpl(int64_t width, int64_t mult) {
  fc1 = register_module("fc1", torch::nn::Linear(width, mult * width));
  fc2 = register_module("fc2", torch::nn::Linear(mult * width, width));
}

torch::Tensor FeedForwardImpl::forward(const torch::Tensor& x) { return fc2->forward(torch::gelu(fc1->forward(x))); }

torch::Tensor concat_masks(const torch::Tensor& a, int64_t ta, const torch::Tensor& b, int64_t tb, int64_t batch,
                           const torch::Device& device) {
  if (!a.defined() && !b.defined()) return {};
  auto full = [&](const torch::Tensor& m, int64_t t) {
    return m.defined() ? m.to(torch::kBool) : torch::ones({batch, t}, torch::TensorOptions(device).dtype(torch::kBool));
  };
  return torch::cat({full(a, ta), full(b, tb)}, 1);
}

}  // namespace sensvla::policy
