// State-history encoder (SPEC §4.2): the 10 normalised states before the
// observation -> a 1-D conv net of three stages of increasing width ->
// either one mean-pooled token or `tokens` Perceiver latents, at the context
// width W (the expert width), ready to be concatenated with the projected
// VLM context.
//
// Masking: a keep mask over history steps zeroes dropped steps before the
// convolutions (training's step dropout) and excludes them from the mean
// and from the resampler's keys. The `no-state-hist` ablation and the
// trainer's full dropout do not reach this module: they mask its output
// tokens out of the expert's context instead (model.h).
//
// Legend: B batch, L history length, S = 20 state dims, C_i stage widths,
// N latents, W width.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/modules/normalization.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <vector>

#include "policy/attention.h"
#include "core/torch_compat.h"

namespace sensvla {
struct HistoryConfig;
}

namespace sensvla::policy {

// Perceiver resampler: N learned latents, each layer cross-attends from the
// latents to the inputs and runs a feed-forward, both pre-norm residual.
struct ResamplerImpl : torch::nn::Module {
  ResamplerImpl(int64_t width, int64_t heads, int64_t latents, int64_t depth);
  // inputs [B, T, W], mask [B, T] bool or undefined -> [B, N, W]
  torch::Tensor forward(const torch::Tensor& inputs, const torch::Tensor& mask);

  torch::Tensor latents;                  // [N, W]
  torch::nn::ModuleList layers{nullptr};  // depth x {norm_q, norm_kv, attn, norm_ff, ff}
  compat::LayerNorm norm_out{nullptr};
};
TORCH_MODULE(Resampler);

// conv(x) of an odd-kernel, stride-1, "same"-padded Conv1d as im2col and a
// matmul: x [B, C, L] -> [B, out, L], the module's weight and bias.
// LibTorch 1.13's oneDNN Conv1d backward returned garbage weight gradients
// (1e9 to 1e29, different from run to run) for these small shapes, which
// made training irreproducible; this path is exact and at L = 10 as fast.
torch::Tensor conv1d_same(const torch::Tensor& x, const torch::nn::Conv1dImpl& conv);

struct StateHistoryEncoderImpl : torch::nn::Module {
  StateHistoryEncoderImpl(const HistoryConfig& config, int64_t history_length, int64_t width, int64_t heads);
  // history [B, L, S], keep [B, L] bool or undefined -> tokens [B, N, W]
  // (N = 1 when mean-pooled).
  torch::Tensor forward(const torch::Tensor& history, const torch::Tensor& keep = {});
  int64_t tokens() const { return n_tokens; }

  int64_t history_length, n_tokens;
  torch::nn::ModuleList convs{nullptr};  // 3 x Conv1d(C_{i-1}, C_i, 3, padding 1), GELU after each
  torch::nn::Linear proj{nullptr};       // [W, C_3]
  torch::Tensor step_embed;              // [L, W] learned, resampler path only
  Resampler resampler{nullptr};          // resampler path only
};
TORCH_MODULE(StateHistoryEncoder);

}  // namespace sensvla::policy
