// State-history encoder and the Perceiver resampler it uses.
#include "policy/history.h"

#include "core/config.h"
#include "vlm/state_token.h"

namespace sensvla::policy {

namespace {
// One resampler layer; kept as a module so parameter names read
// "layers.<i>.attn.q.weight" etc.
struct ResamplerLayerImpl : torch::nn::Module {
  ResamplerLayerImpl(int64_t width, int64_t heads) {
    norm_q = register_module("norm_q", compat::LayerNorm(torch::nn::LayerNormOptions({width})));
    norm_kv = register_module("norm_kv", compat::LayerNorm(torch::nn::LayerNormOptions({width})));
    attn = register_module("attn", Attention(width, heads));
    norm_ff = register_module("norm_ff", compat::LayerNorm(torch::nn::LayerNormOptions({width})));
    ff = register_module("ff", FeedForward(width));
  }
  compat::LayerNorm norm_q{nullptr}, norm_kv{nullptr}, norm_ff{nullptr};
  Attention attn{nullptr};
  FeedForward ff{nullptr};
};
TORCH_MODULE(ResamplerLayer);
}  // namespace

torch::Tensor conv1d_same(const torch::Tensor& x, const torch::nn::Conv1dImpl& conv) {
  const int64_t k = conv.weight.size(2), out = conv.weight.size(0);
  const int64_t b = x.size(0), c = x.size(1), l = x.size(2);
  auto cols = torch::constant_pad_nd(x, {k / 2, k / 2}).unfold(2, k, 1);  // [B, C, L, k]
  cols = cols.permute({0, 2, 1, 3}).reshape({b, l, c * k});               // [B, L, C*k]
  auto y = torch::matmul(cols, conv.weight.reshape({out, c * k}).t());   // [B, L, out]
  if (conv.bias.defined()) y = y + conv.bias;
  return y.transpose(1, 2);  // [B, out, L]
}

ResamplerImpl::ResamplerImpl(int64_t width, int64_t heads, int64_t n_latents, int64_t depth) {
  // Small latents, as for learned position embeddings: the first layer's
  // norm rescales them, so only their directions matter.
  latents = register_parameter("latents", torch::randn({n_latents, width}) * 0.02);
  layers = register_module("layers", torch::nn::ModuleList());
  for (int64_t i = 0; i < depth; ++i) layers->push_back(ResamplerLayer(width, heads));
  norm_out = register_module("norm_out", compat::LayerNorm(torch::nn::LayerNormOptions({width})));
}

torch::Tensor ResamplerImpl::forward(const torch::Tensor& inputs, const torch::Tensor& mask) {
  TORCH_CHECK(inputs.dim() == 3 && inputs.size(2) == latents.size(1), "resampler inputs: expected [B, T, ",
              latents.size(1), "], found ", inputs.sizes());
  auto x = latents.unsqueeze(0).expand({inputs.size(0), -1, -1}).to(inputs.scalar_type());  // [B, N, W]
  for (const auto& m : *layers) {
    auto* layer = m->as<ResamplerLayerImpl>();
    auto kv = layer->attn->project(layer->norm_kv(inputs), mask);
    x = x + layer->attn->attend(layer->norm_q(x), kv, false);
    x = x + layer->ff(layer->norm_ff(x));
  }
  return norm_out(x);
}

StateHistoryEncoderImpl::StateHistoryEncoderImpl(const HistoryConfig& c, int64_t length, int64_t width, int64_t heads)
    : history_length(length), n_tokens(c.tokens) {
  convs = register_module("convs", torch::nn::ModuleList());
  int64_t in = vlm::kStateDim;
  for (int ch : c.channels) {
    // Kernel 3 with same-padding: the series is only 10 steps long, so no
    // striding; three stages see 7 steps each, enough for rates and trends.
    convs->push_back(torch::nn::Conv1d(torch::nn::Conv1dOptions(in, ch, 3).padding(1)));
    in = ch;
  }
  proj = register_module("proj", torch::nn::Linear(in, width));
  if (n_tokens > 1) {
    step_embed = register_parameter("step_embed", torch::randn({length, width}) * 0.02);
    resampler = register_module("resampler", Resampler(width, heads, n_tokens, c.resampler_depth));
  }
}

torch::Tensor StateHistoryEncoderImpl::forward(const torch::Tensor& history, const torch::Tensor& keep) {
  TORCH_CHECK(history.dim() == 3 && history.size(1) == history_length && history.size(2) == vlm::kStateDim,
              "state history: expected [B, ", history_length, ", ", vlm::kStateDim, "], found ", history.sizes());
  TORCH_CHECK(!keep.defined() || keep.sizes() == history.sizes().slice(0, 2), "history keep mask: expected [",
              history.size(0), ", ", history_length, "], found ", keep.sizes());
  auto x = history;
  if (keep.defined()) x = x * keep.unsqueeze(2).to(x.scalar_type());
  x = x.transpose(1, 2);  // [B, S, L]: channels first for Conv1d
  for (const auto& conv : *convs) x = torch::gelu(conv1d_same(x, *conv->as<torch::nn::Conv1dImpl>()));
  auto feats = proj(x.transpose(1, 2));  // [B, L, W]
  if (n_tokens == 1) {
    if (!keep.defined()) return feats.mean(1, true);
    auto w = keep.to(feats.scalar_type()).unsqueeze(2);  // [B, L, 1]
    return (feats * w).sum(1, true) / w.sum(1, true).clamp_min(1.0);
  }
  return resampler(feats + step_embed.to(feats.scalar_type()), keep);
}

}  // namespace sensvla::policy
