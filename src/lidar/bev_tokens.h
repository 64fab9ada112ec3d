// BEV tokens for the action expert (SPEC §4.3): the BEV map B flattened to
// spatial tokens -> linear to the expert width -> learned 2-D positional
// embedding -> Perceiver resampler (learned latents; per layer a
// cross-attention whose keys are the spatial tokens and the latents, as in
// Flamingo, then an MLP; pre-LayerNorm residuals) -> T tokens.
//
// These parameters train with the policy (learning rate group
// "bev_resampler"); the encoder before B is frozen.
//
// Token dropout: draw_token_keep() gives a keep mask [b, T]; forward zeroes
// the dropped tokens, and the consumer must also pass the mask to its
// cross-attention as the key mask (a zero key would still take weight).
//
// Legend: b batch, C_B BEV channels, H x W BEV map, N = H * W spatial
// tokens, T output tokens, D expert width, h heads.
#pragma once

#include <ATen/core/Generator.h>
#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>

#include <optional>

#include "core/config.h"
#include "lidar/encoder.h"
#include "core/torch_compat.h"

namespace sensvla::lidar {

struct ResamplerLayerImpl : torch::nn::Module {
  ResamplerLayerImpl(int64_t width, int64_t heads);
  // latents [b, T, D], inputs [b, N, D] -> latents [b, T, D]
  torch::Tensor forward(const torch::Tensor& latents, const torch::Tensor& inputs);

  int64_t heads = 0;
  compat::LayerNorm norm_latents{nullptr}, norm_inputs{nullptr}, norm_mlp{nullptr};  // [D]
  torch::nn::Linear q{nullptr}, k{nullptr}, v{nullptr}, o{nullptr};                   // [D, D], no bias
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};                                       // [4D, D], [D, 4D]
};
TORCH_MODULE(ResamplerLayer);

struct BevTokenizerImpl : torch::nn::Module {
  // BEV map shape from the encoder; T, depth from bev; D, h from the expert.
  BevTokenizerImpl(const BevShape& shape, const BevConfig& bev, int64_t width, int64_t heads);
  // Sizes of the whole config (bev_shape(config.lidar), config.bev, config.expert).
  explicit BevTokenizerImpl(const Config& config);

  // bev [b, C_B, H, W], keep [b, T] bool or none -> tokens [b, T, D]; dropped tokens are zero.
  torch::Tensor forward(const torch::Tensor& bev, const std::optional<torch::Tensor>& keep = std::nullopt);

  BevShape shape;
  torch::nn::Linear proj{nullptr};      // [D, C_B] + bias [D]
  torch::Tensor row_embed;              // [H, D]: positional embedding, added per BEV row (y)
  torch::Tensor col_embed;              // [W, D]: and per BEV column (x)
  torch::Tensor latents;                // [T, D]
  torch::nn::ModuleList layers{nullptr};  // resampler_depth ResamplerLayer
  compat::LayerNorm norm_out{nullptr};  // [D]
};
TORCH_MODULE(BevTokenizer);

// Token dropout for training: each token kept with probability 1 - p,
// independently, from `generator` (CPU); at least one token per sample is
// always kept. -> [batch, tokens] bool on `device`.
torch::Tensor draw_token_keep(int64_t batch, int64_t tokens, double p, at::Generator& generator,
                              const torch::Device& device = torch::kCPU);

}  // namespace sensvla::lidar
