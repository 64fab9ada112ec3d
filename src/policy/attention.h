// Attention building blocks of the action expert and the resamplers:
// multi-head attention whose key/value projection is a separate step (so a
// cross-attention can project its context once per observation and reuse
// it), a GELU feed-forward, and the key-mask convention shared by both.
//
// Key masks are boolean, true = attend. A query row whose keys are all
// masked (e.g. the `no-bev` ablation masks every BEV token) attends nothing:
// its output is exactly zero. We never hand an all-false row to the kernel
// (the fused CUDA kernels answer NaN there); such rows attend everything and
// are zeroed afterwards, so forward and backward stay finite.
//
// Legend: B batch, Tq queries, Tk keys, W width, H heads, Dh = W / H.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

namespace sensvla::policy {

// Projected keys and values of one attention's source, with its key mask.
struct KeyValue {
  torch::Tensor k;     // [B, H, Tk, Dh]
  torch::Tensor v;     // [B, H, Tk, Dh]
  torch::Tensor mask;  // [B, Tk] bool, or undefined: every key is valid
};

struct AttentionImpl : torch::nn::Module {
  AttentionImpl(int64_t width, int64_t heads);
  // source [B, Tk, W], mask [B, Tk] bool or undefined -> projected keys/values
  KeyValue project(const torch::Tensor& source, const torch::Tensor& mask);
  // x [B, Tq, W] attends to kv -> [B, Tq, W]. causal: query i sees keys <= i
  // (self-attention only, Tq == Tk).
  torch::Tensor attend(const torch::Tensor& x, const KeyValue& kv, bool causal);
  // The attention probabilities attend(x, kv, false) applies, recomputed
  // plainly on the side (float32 softmax of q k^T / sqrt(Dh) over the valid
  // keys): [B, H, Tq, Tk], each row summing to 1, rows of a sample without
  // a valid key all zero. For diagnostics; attend() does not use it.
  torch::Tensor weights(const torch::Tensor& x, const KeyValue& kv);
  // Self-attention of x with itself (keys are recomputed every call).
  torch::Tensor forward(const torch::Tensor& x, bool causal) { return attend(x, project(x, {}), causal); }

  int64_t heads, head_dim;
  torch::nn::Linear q{nullptr}, k{nullptr}, v{nullptr}, o{nullptr};  // each [W, W] + bias
};
TORCH_MODULE(Attention);

// Linear(W, mult·W) -> GELU -> Linear(mult·W, W).
struct FeedForwardImpl : torch::nn::Module {
  FeedForwardImpl(int64_t width, int64_t mult = 4);
  torch::Tensor forward(const torch::Tensor& x);  // [..., W] -> [..., W]
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(FeedForward);

// Concatenates two key masks along keys, materialising undefined ones as
// all-true of the matching length. a [B, Ta] / b [B, Tb] -> [B, Ta + Tb].
torch::Tensor concat_masks(const torch::Tensor& a, int64_t ta, const torch::Tensor& b, int64_t tb, int64_t batch,
                           const torch::Device& device);

}  // namespace sensvla::policy
