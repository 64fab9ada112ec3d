// BEV tokenizer and Perceiver resampler (see bev_tokens.h).
#include "lidar/bev_tokens.h"

#include <torch/torch.h>

#include <cmath>

#include "core/error.h"
#include "core/torch_compat.h"

namespace sensvla::lidar {
namespace {

namespace nn = torch::nn;

nn::Linear linear(int64_t in, int64_t out, bool bias) { return nn::Linear(nn::LinearOptions(in, out).bias(bias)); }
compat::LayerNorm layer_norm(int64_t width) { return compat::LayerNorm(nn::LayerNormOptions({width})); }

// [b, L, D] -> [b, h, L, D / h]
torch::Tensor split_heads(const torch::Tensor& x, int64_t heads) {
  return x.view({x.size(0), x.size(1), heads, x.size(2) / heads}).transpose(1, 2);
}

}  // namespace

ResamplerLayerImpl::ResamplerLayerImpl(int64_t width, int64_t heads_) : heads(heads_) {
  TORCH_CHECK(heads > 0 && width % heads == 0, "resampler: width ", width, " is not a multiple of heads ", heads);
  norm_latents = register_module("norm_latents", layer_norm(width));
  norm_inputs = register_module("norm_inputs", layer_norm(width));
  q = register_module("q", linear(width, width, false));
  k = register_module("k", linear(width, width, false));
  v = register_module("v", linear(width, width, false));
  o = register_module("o", linear(width, width, false));
  norm_mlp = register_module("norm_mlp", layer_norm(width));
  fc1 = register_module("fc1", linear(width, 4 * width, true));
  fc2 = register_module("fc2", linear(4 * width, width, true));
}

torch::Tensor ResamplerLayerImpl::forward(const torch::Tensor& latents, const torch::Tensor& inputs) {
  const int64_t b = latents.size(0), t = latents.size(1), d = latents.size(2);
  auto query = norm_latents(latents);
  // Keys and values over the spatial tokens and the latents themselves, so a
  // latent can keep its own content when the map has nothing for it.
  auto source = torch::cat({norm_inputs(inputs), query}, 1);  // [b, N + T, D]
  auto qh = split_heads(q(query), heads), kh = split_heads(k(source), heads), vh = split_heads(v(source), heads);
  double scale = 1.0 / std::sqrt(static_cast<double>(d / heads));
  auto attended = compat::attention(qh, kh, vh, std::nullopt, /*causal=*/false, scale);  // [b, h, T, D / h]
  auto x = latents + o(attended.transpose(1, 2).reshape({b, t, d}));
  return x + fc2(torch::gelu(fc1(norm_mlp(x))));
}

BevTokenizerImpl::BevTokenizerImpl(const BevShape& shape_, const BevConfig& bev, int64_t width, int64_t heads)
    : shape(shape_) {
  bev.validate();
  proj = register_module("proj", linear(shape.channels, width, true));
  // Small normal initialisation, as for token embeddings: the latents and
  // positions start near zero and grow with training.
  row_embed = register_parameter("row_embed", torch::randn({shape.height, width}) * 0.02);
  col_embed = register_parameter("col_embed", torch::randn({shape.width, width}) * 0.02);
  latents = register_parameter("latents", torch::randn({bev.tokens, width}) * 0.02);
  layers = register_module("layers", nn::ModuleList());
  for (int i = 0; i < bev.resampler_depth; ++i) layers->push_back(ResamplerLayer(width, heads));
  norm_out = register_module("norm_out", layer_norm(width));
}

BevTokenizerImpl::BevTokenizerImpl(const Config& config)
    : BevTokenizerImpl(bev_shape(config.lidar), config.bev, config.expert.width, config.expert.heads) {}

torch::Tensor BevTokenizerImpl::forward(const torch::Tensor& bev, const std::optional<torch::Tensor>& keep) {
  TORCH_CHECK(bev.dim() == 4 && bev.size(1) == shape.channels && bev.size(2) == shape.height &&
                  bev.size(3) == shape.width,
              "BEV tokenizer: expected B [b, ", shape.channels, ", ", shape.height, ", ", shape.width, "], got ",
              bev.sizes());
  const int64_t b = bev.size(0), width = latents.size(1);
  auto x = proj(bev.flatten(2).transpose(1, 2));  // [b, N, D], token n = iy * W + ix
  auto position = (row_embed.unsqueeze(1) + col_embed.unsqueeze(0)).view({-1, width});  // [N, D]
  x = x + position;
  auto lat = latents.unsqueeze(0).expand({b, latents.size(0), width});
  for (size_t i = 0; i < layers->size(); ++i) lat = layers->at<ResamplerLayerImpl>(i).forward(lat, x);
  auto tokens = norm_out(lat);  // [b, T, D]
  if (keep.has_value()) {
    TORCH_CHECK(keep->scalar_type() == torch::kBool && keep->dim() == 2 && keep->size(0) == b &&
                    keep->size(1) == latents.size(0),
                "BEV tokenizer: keep mask [", b, ", ", latents.size(0), "] bool expected, got ", keep->sizes());
    tokens = tokens * keep->unsqueeze(2).to(tokens.scalar_type());
  }
  return tokens;
}

torch::Tensor draw_token_keep(int64_t batch, int64_t tokens, double p, at::Generator& generator,
                              const torch::Device& device) {
  if (!(p >= 0.0 && p < 1.0)) throw_bad_input("bev.token_dropout: expected a probability in [0, 1), got " + std::to_string(p));
  auto keep = torch::rand({batch, tokens}, generator) >= p;
  auto empty = keep.any(1).logical_not().nonzero().squeeze(1);
  if (empty.numel() > 0) {
    auto pick = torch::randint(tokens, {empty.numel()}, generator, torch::kInt64);
    keep.index_put_({empty, pick}, true);
  }
  return keep.to(device);
}

}  // namespace sensvla::lidar
