// Action expert: hyper-parameters from ExpertConfig, modules declared in the
// constructors, then the forward (see expert.h for the diagram).
#include "policy/expert.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/config.h"
#include "core/error.h"

namespace sensvla::policy {

CrossSource parse_cross_source(const std::string& name) {
  if (name == "vlm") return CrossSource::Vlm;
  if (name == "bev") return CrossSource::Bev;
  if (name == "both") return CrossSource::Both;
  throw_bad_input("expert.cross_sources: '" + name + "': expected vlm, bev or both");
}

const char* cross_source_name(CrossSource source) {
  switch (source) {
    case CrossSource::Vlm:
      return "vlm";
    case CrossSource::Bev:
      return "bev";
    case CrossSource::Both:
      return "both";
  }
  return "?";
}

namespace {
compat::LayerNorm layer_norm(int64_t width) { return compat::LayerNorm(torch::nn::LayerNormOptions({width})); }
}  // namespace

ExpertLayerImpl::ExpertLayerImpl(int64_t width, int64_t heads, double dropout_, bool cross, CrossSource source_)
    : has_cross(cross), source(source_), dropout(dropout_) {
  norm_self = register_module("norm_self", layer_norm(width));
  self_attn = register_module("self_attn", Attention(width, heads));
  if (has_cross) {
    norm_cross = register_module("norm_cross", layer_norm(width));
    cross_attn = register_module("cross_attn", Attention(width, heads));
    if (source == CrossSource::Bev) gate = register_parameter("gate", torch::zeros({1}));
  }
  norm_ff = register_module("norm_ff", layer_norm(width));
  ff = register_module("ff", FeedForward(width));
}

KeyValue ExpertLayerImpl::project(const ExpertContext& c) {
  TORCH_CHECK(has_cross, "expert layer 0 has no cross-attention");
  const bool needs_bev = source != CrossSource::Vlm;
  TORCH_CHECK(!needs_bev || c.bev.defined(), "expert: a ", cross_source_name(source),
              " cross-attention needs BEV tokens, none given");
  TORCH_CHECK(c.context.defined() || source == CrossSource::Bev, "expert: context tokens missing");
  if (source == CrossSource::Vlm) return cross_attn->project(c.context, c.context_mask);
  if (source == CrossSource::Bev) return cross_attn->project(c.bev, c.bev_mask);
  auto mask =
      concat_masks(c.context_mask, c.context.size(1), c.bev_mask, c.bev.size(1), c.context.size(0), c.context.device());
  return cross_attn->project(torch::cat({c.context, c.bev.to(c.context.scalar_type())}, 1), mask);
}

int64_t ExpertLayerImpl::bev_from(const ExpertContext& c) const {
  if (!has_cross || source == CrossSource::Vlm) return -1;
  return source == CrossSource::Bev ? 0 : c.context.size(1);
}

torch::Tensor ExpertLayerImpl::forward(const torch::Tensor& x_in, const KeyValue* cross, torch::Tensor* cross_query) {
  auto x = x_in;
  auto drop = [&](const torch::Tensor& y) { return torch::dropout(y, dropout, is_training()); };
  // Layer 0 lets every chunk step see every other; later layers are causal
  // so that step k's features only depend on steps <= k of the noised chunk.
  x = x + drop(self_attn(norm_self(x), /*causal=*/has_cross));
  if (has_cross) {
    TORCH_CHECK(cross != nullptr, "expert cross layer called without keys/values");
    auto query = norm_cross(x);
    auto attn = drop(cross_attn->attend(query, *cross, false));
    if (cross_query) *cross_query = query;
    x = gate.defined() ? x + torch::tanh(gate).to(x.scalar_type()) * attn : x + attn;
  }
  return x + drop(ff(norm_ff(x)));
}

torch::Tensor time_features(const torch::Tensor& t, int64_t dim) {
  TORCH_CHECK(t.dim() == 1, "flow time: expected [B], found ", t.sizes());
  const int64_t half = dim / 2;
  auto i = torch::arange(half, t.options().dtype(torch::kFloat32));
  auto freq = torch::exp(i * (-std::log(10000.0) / static_cast<double>(half)));    // [half]
  auto angle = (t.to(torch::kFloat32) * 1000.0).unsqueeze(1) * freq.unsqueeze(0);  // [B, half]
  return torch::cat({torch::cos(angle), torch::sin(angle)}, 1);
}

ActionExpertImpl::ActionExpertImpl(const ExpertConfig& c, const std::vector<CrossSource>& sources, int64_t length)
    : width(c.width), chunk_length(length), time_dim(c.time_embed_dim) {
  TORCH_CHECK(static_cast<int>(sources.size()) == c.layers - 1, "expert: ", c.layers - 1,
              " cross sources expected, got ", sources.size());
  in_proj = register_module("in_proj", torch::nn::Linear(kActionDim, width));
  pos_embed = register_parameter("pos_embed", torch::randn({length, width}) * 0.02);
  time_fc1 = register_module("time_fc1", torch::nn::Linear(time_dim, width));
  time_fc2 = register_module("time_fc2", torch::nn::Linear(width, width));
  layers = register_module("layers", torch::nn::ModuleList());
  layers->push_back(ExpertLayer(width, c.heads, c.dropout, false, CrossSource::Vlm));
  for (auto s : sources) layers->push_back(ExpertLayer(width, c.heads, c.dropout, true, s));
  norm_out = register_module("norm_out", layer_norm(width));
  out_proj = register_module("out_proj", torch::nn::Linear(width, kActionDim));
}

bool ActionExpertImpl::reads_bev() const {
  for (size_t i = 1; i < layers->size(); ++i)
    if (layers->ptr(i)->as<ExpertLayerImpl>()->source != CrossSource::Vlm) return true;
  return false;
}

torch::Tensor ActionExpertImpl::embed(const torch::Tensor& x_t, const torch::Tensor& t) {
  TORCH_CHECK(x_t.dim() == 3 && x_t.size(1) == chunk_length && x_t.size(2) == kActionDim, "noised chunk: expected [B, ",
              chunk_length, ", ", kActionDim, "], found ", x_t.sizes());
  TORCH_CHECK(t.dim() == 1 && t.size(0) == x_t.size(0), "flow time: expected [", x_t.size(0), "], found ", t.sizes());
  auto dtype = in_proj->weight.scalar_type();
  auto temb = time_fc2(torch::silu(time_fc1(time_features(t, time_dim).to(dtype))));  // [B, W]
  return in_proj(x_t.to(dtype)) + pos_embed.unsqueeze(0) + temb.unsqueeze(1);
}

std::vector<std::pair<int, double>> ActionExpertImpl::gate_values() {
  std::vector<std::pair<int, double>> out;
  for (size_t i = 1; i < layers->size(); ++i) {
    auto* layer = layers->ptr(i)->as<ExpertLayerImpl>();
    if (layer->gate.defined())
      out.emplace_back(static_cast<int>(i), std::tanh(layer->gate.detach().to(torch::kCPU, torch::kDouble).item<double>()));
  }
  return out;
}

std::vector<double> BevAttentionProbe::share() const {
  std::vector<double> out;
  for (size_t i = 0; i < mass.size(); ++i)
    // Clamped: a float32 softmax row may sum to 1 + 1e-7.
    out.push_back(rows[i] > 0 ? std::clamp(mass[i] / double(rows[i]), 0.0, 1.0) : std::numeric_limits<double>::quiet_NaN());
  return out;
}

namespace {
// Adds one cross layer's BEV mass for queries `query` [B, A, W] to the probe's slot `layer` (1..).
void measure(BevAttentionProbe& probe, size_t layer, AttentionImpl& attn, const torch::Tensor& query,
             const KeyValue& kv, int64_t bev_from) {
  if (probe.mass.size() < layer) probe.mass.resize(layer, 0.0), probe.rows.resize(layer, 0);
  auto w = attn.weights(query, kv);                  // [B, H, A, Tk]
  auto counted = w.sum(-1).gt(0.5);                  // [B, H, A] rows with a valid key
  probe.rows[layer - 1] += counted.sum().item<int64_t>();
  if (bev_from >= 0) probe.mass[layer - 1] += w.narrow(-1, bev_from, w.size(-1) - bev_from).sum().to(torch::kDouble).item<double>();
}
}  // namespace

ExpertCache ActionExpertImpl::prepare(const ExpertContext& context) {
  ExpertCache cache;
  for (size_t i = 1; i < layers->size(); ++i) {
    auto* layer = layers->ptr(i)->as<ExpertLayerImpl>();
    cache.layers.push_back(layer->project(context));
    cache.bev_from.push_back(layer->bev_from(context));
  }
  return cache;
}

torch::Tensor ActionExpertImpl::forward(const torch::Tensor& x_t, const torch::Tensor& t, const ExpertCache& cache) {
  TORCH_CHECK(cache.layers.size() + 1 == layers->size(), "expert cache: ", cache.layers.size(), " layers, expected ",
              layers->size() - 1);
  TORCH_CHECK(!probe || cache.bev_from.size() == cache.layers.size(), "expert cache: no BEV key offsets for the probe");
  auto x = embed(x_t, t);
  for (size_t i = 0; i < layers->size(); ++i) {
    auto* layer = layers->ptr(i)->as<ExpertLayerImpl>();
    if (i == 0 || !probe) {
      x = layer->forward(x, i == 0 ? nullptr : &cache.layers[i - 1]);
      continue;
    }
    torch::Tensor query;
    x = layer->forward(x, &cache.layers[i - 1], &query);
    measure(*probe, i, *layer->cross_attn, query, cache.layers[i - 1], cache.bev_from[i - 1]);
  }
  return out_proj(norm_out(x));
}

torch::Tensor ActionExpertImpl::forward_uncached(const torch::Tensor& x_t, const torch::Tensor& t,
                                                 const ExpertContext& context) {
  auto x = embed(x_t, t);
  for (size_t i = 0; i < layers->size(); ++i) {
    auto* layer = layers->ptr(i)->as<ExpertLayerImpl>();
    if (i == 0) {
      x = layer->forward(x, nullptr);
    } else {
      auto kv = layer->project(context);
      torch::Tensor query;
      x = layer->forward(x, &kv, probe ? &query : nullptr);
      if (probe) measure(*probe, i, *layer->cross_attn, query, kv, layer->bev_from(context));
    }
  }
  return out_proj(norm_out(x));
}

}  // namespace sensvla::policy
