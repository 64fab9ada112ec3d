// The action expert (SPEC §4.4): a small transformer over the noised action
// chunk that predicts the flow velocity, conditioned on the flow time and,
// through cross-attention, on the observation's context tokens.
//
//   x_t [B, A, 6] -> in_proj -> + pos_embed[A] + time_mlp(sinusoid(t))
//   layer 0:    x += SelfAttn(LN x) (bidirectional);        x += FF(LN x)
//   layer 1..:  x += SelfAttn(LN x) (causal over chunk steps)
//               x += CrossAttn(LN x, source)   source: vlm | both
//               x += tanh(g) · CrossAttn(LN x, BEV)        source: bev, g = 0 at init
//               x += FF(LN x)
//   -> LN -> out_proj -> velocity [B, A, 6]
// Dropout (expert.dropout) acts on every residual branch in training.
//
// `vlm` is the context C = [proj(C_vlm); history tokens]; `bev` the BEV
// tokens; `both` their concatenation (keys and masks). Only the pure-BEV
// cross-attention is gated: that is the pathway a new modality enters by,
// while a `both` layer also carries the VLM context, which must not be
// switched off at initialisation (decision in docs/policy.md).
//
// Cross-attention keys/values depend on the observation only, so prepare()
// projects them once and every evaluation of the flow solver reuses them;
// forward_uncached() recomputes them each call and is the reference.
//
// Diagnostics (docs/eval.md): with a BevAttentionProbe attached, every
// forward also measures, per cross layer, the share of attention mass its
// queries put on BEV keys, from a plain softmax computed beside the fused
// one; the outputs are bit for bit those without the probe.
//
// Legend: B batch, A chunk length, W width, Tc context tokens, Tb BEV tokens.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <string>
#include <utility>
#include <vector>

#include "core/norm_stats.h"  // kActionDim
#include "policy/attention.h"
#include "core/torch_compat.h"

namespace sensvla {
struct ExpertConfig;
}

namespace sensvla::policy {

enum class CrossSource { Vlm, Bev, Both };
CrossSource parse_cross_source(const std::string& name);  // "vlm" | "bev" | "both"
const char* cross_source_name(CrossSource source);

// What the cross-attentions read, per observation.
struct ExpertContext {
  torch::Tensor context;       // [B, Tc, W] projected C_vlm followed by history tokens
  torch::Tensor context_mask;  // [B, Tc] bool, or undefined: all valid
  torch::Tensor bev;           // [B, Tb, W], or undefined when no layer reads BEV
  torch::Tensor bev_mask;      // [B, Tb] bool, or undefined: all valid
};

// Projected keys/values of every cross-attention layer (layers 1..).
struct ExpertCache {
  std::vector<KeyValue> layers;
  std::vector<int64_t> bev_from;  // per layer: index of its first BEV key (0 bev, Tc both), -1: none (vlm)
};

// Cross-attention mass on BEV keys, accumulated over every forward while
// attached (ActionExpertImpl::probe): a row is one (sample, head, query)
// softmax over one layer's keys; rows of samples without a valid key
// (all masked) are not counted.
struct BevAttentionProbe {
  std::vector<double> mass;   // [layers - 1] summed BEV mass of the counted rows
  std::vector<int64_t> rows;  // [layers - 1] counted rows
  // mass / rows per cross layer, in [0, 1]; NaN where no row was counted.
  std::vector<double> share() const;
};

struct ExpertLayerImpl : torch::nn::Module {
  // cross = false: layer 0 (bidirectional self-attention, no cross-attention).
  ExpertLayerImpl(int64_t width, int64_t heads, double dropout, bool cross, CrossSource source);
  KeyValue project(const ExpertContext& context);  // cross layers only
  // Where this layer's BEV keys start in its keys for `context`; -1: it reads none.
  int64_t bev_from(const ExpertContext& context) const;
  // x [B, A, W]; cross: this layer's keys/values (ignored by layer 0).
  // cross_query (optional) receives the cross-attention's query input
  // LN(x) [B, A, W] (for the probe).
  torch::Tensor forward(const torch::Tensor& x, const KeyValue* cross, torch::Tensor* cross_query = nullptr);

  bool has_cross;
  CrossSource source;
  double dropout;
  compat::LayerNorm norm_self{nullptr}, norm_cross{nullptr}, norm_ff{nullptr};
  Attention self_attn{nullptr}, cross_attn{nullptr};
  FeedForward ff{nullptr};
  torch::Tensor gate;  // [1], BEV layers only; tanh(0) = 0 at init
};
TORCH_MODULE(ExpertLayer);

// Sinusoidal features of the flow time: t [B] in [0, 1] -> [B, dim],
// cat(cos(1000 t f), sin(1000 t f)), f_i = 10000^(-i / (dim/2)). The factor
// 1000 spreads t over the frequency range the way integer diffusion steps do.
torch::Tensor time_features(const torch::Tensor& t, int64_t dim);

struct ActionExpertImpl : torch::nn::Module {
  // `sources`: one per layer after layer 0 (the config's list, or all Vlm
  // for the baseline).
  ActionExpertImpl(const ExpertConfig& config, const std::vector<CrossSource>& sources, int64_t chunk_length);

  ExpertCache prepare(const ExpertContext& context);
  // x_t [B, A, 6], t [B] -> velocity [B, A, 6]
  torch::Tensor forward(const torch::Tensor& x_t, const torch::Tensor& t, const ExpertCache& cache);
  torch::Tensor forward_uncached(const torch::Tensor& x_t, const torch::Tensor& t, const ExpertContext& context);
  // The input embedding alone: [B, A, W] (exposed for layer-by-layer tests).
  torch::Tensor embed(const torch::Tensor& x_t, const torch::Tensor& t);
  bool reads_bev() const;
  // tanh(g) of each gated (bev) layer's saved gate, by layer index 1..
  std::vector<std::pair<int, double>> gate_values();

  BevAttentionProbe* probe = nullptr;  // not owned; measured by forward and forward_uncached
  int64_t width, chunk_length, time_dim;
  torch::nn::Linear in_proj{nullptr};     // [W, 6]
  torch::Tensor pos_embed;                // [A, W] learned chunk-position embedding
  torch::nn::Linear time_fc1{nullptr};    // [W, time_dim]
  torch::nn::Linear time_fc2{nullptr};    // [W, W]
  torch::nn::ModuleList layers{nullptr};  // ExpertLayer x expert.layers
  compat::LayerNorm norm_out{nullptr};
  torch::nn::Linear out_proj{nullptr};  // [6, W]
};
TORCH_MODULE(ActionExpert);

}  // namespace sensvla::policy
