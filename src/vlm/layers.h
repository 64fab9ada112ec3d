// The small building blocks of the backbone: Linear, LayerNorm, RMSNorm,
// Embedding. Unlike torch::nn's, they allocate their parameters
// uninitialised (torch::empty) in the requested dtype and device and never
// run an initialiser: every value comes from a checkpoint, so a 2B model is
// never first materialised in float32 with Kaiming init (which would cost
// time and twice the memory). Parameter names are the checkpoint's.
//
// Legend: D features in, O features out, ... any leading dims.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

namespace sensvla::vlm {

// y = x W^T + b. `weight_shape` overrides [O, D] for weights stored in
// another layout that flattens to it (the Conv3d patch embedding).
struct LinearImpl : torch::nn::Module {
  LinearImpl(int64_t in, int64_t out, bool bias, const torch::TensorOptions& options,
             std::vector<int64_t> weight_shape = {}) {
    if (weight_shape.empty()) weight_shape = {out, in};
    weight = register_parameter("weight", torch::empty(weight_shape, options), false);
    if (bias) this->bias = register_parameter("bias", torch::empty({out}, options), false);
    TORCH_CHECK(weight.numel() == in * out, "Linear: weight shape does not flatten to [out, in]");
  }
  // x [..., D] -> [..., O]
  torch::Tensor forward(const torch::Tensor& x) {
    return torch::linear(x, weight.dim() == 2 ? weight : weight.flatten(1), bias);
  }
  torch::Tensor weight;  // [O, D] (or a shape flattening to it)
  torch::Tensor bias;    // [O] or undefined
};
TORCH_MODULE(Linear);

// LayerNorm over the last dim, with weight and bias.
struct LayerNormImpl : torch::nn::Module {
  LayerNormImpl(int64_t dim, double eps, const torch::TensorOptions& options) : eps(eps) {
    weight = register_parameter("weight", torch::empty({dim}, options), false);
    bias = register_parameter("bias", torch::empty({dim}, options), false);
  }
  // x [..., D] -> [..., D]
  // (The input is cast to the weight's dtype: under CPU autocast a matmul hands
  // over bf16, which LibTorch 1.13's CPU layer_norm rejects with float weights.)
  torch::Tensor forward(const torch::Tensor& x) {
    return torch::layer_norm(x.to(weight.scalar_type()), {weight.size(0)}, weight, bias, eps);
  }
  double eps;
  torch::Tensor weight;  // [D]
  torch::Tensor bias;    // [D]
};
TORCH_MODULE(LayerNorm);

// Qwen's RMSNorm: the mean square in float32, the normalised value cast back
// to the input dtype *before* the weight multiplies it (the order matters in
// bf16).
struct RMSNormImpl : torch::nn::Module {
  RMSNormImpl(int64_t dim, double eps, const torch::TensorOptions& options) : eps(eps) {
    weight = register_parameter("weight", torch::empty({dim}, options), false);
  }
  // x [..., D] -> [..., D]
  torch::Tensor forward(const torch::Tensor& x) {
    auto h = x.to(torch::kFloat32);
    h = h * torch::rsqrt(h.pow(2).mean(-1, true) + eps);
    return weight * h.to(x.scalar_type());
  }
  double eps;
  torch::Tensor weight;  // [D]
};
TORCH_MODULE(RMSNorm);

struct EmbeddingImpl : torch::nn::Module {
  EmbeddingImpl(int64_t rows, int64_t dim, const torch::TensorOptions& options) {
    weight = register_parameter("weight", torch::empty({rows, dim}, options), false);
  }
  // ids [...] int64 -> [..., D]
  torch::Tensor forward(const torch::Tensor& ids) { return torch::embedding(weight, ids); }
  torch::Tensor weight;  // [rows, D]
};
TORCH_MODULE(Embedding);

}  // namespace sensvla::vlm
