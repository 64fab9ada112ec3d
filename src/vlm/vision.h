// The Qwen3-VL vision tower: patch embedding (the Conv3d weight used as a
// linear map), bilinearly interpolated learned position embedding, pre-norm
// ViT blocks with 2-D rotary attention within each frame, DeepStack mergers
// tapped after configured blocks, and the final 2×2 patch merger. Module
// names are the checkpoint's below "model.visual.".
//
// Patches arrive in merge-block order: the m×m patches (m = spatial merge,
// 2) of one merged token are consecutive, rows of merged tokens left to
// right, top to bottom. Every per-patch table built here (position
// embedding, rotary angles) uses the same order, so merging is a plain view.
//
// Legend: N patches (all images), Dv vision width, Hv heads, Dhv = Dv / Hv,
// P = 3·2·16·16 patch values, M = N / m² merged tokens, Do = text width.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <array>
#include <vector>

#include "vlm/layers.h"
#include "vlm/qwen3vl_config.h"

namespace sensvla::vlm {

using Grid = std::array<int64_t, 3>;  // (t, h, w) in patches

// Position embedding for each patch of every grid, in merge-block order:
// bilinear between the four table rows around (r (S-1) / (h-1), c (S-1) / (w-1))
// with S = table side (align_corners). table [S², Dv] (any float dtype) ->
// [N, Dv] float32 (weights and sum in float32, as transformers).
torch::Tensor interpolate_pos_embed(const torch::Tensor& table, const std::vector<Grid>& grids, int64_t merge);
// Full-resolution (row, col) of each patch in merge-block order, [N, 2] int64.
torch::Tensor patch_coordinates(const std::vector<Grid>& grids, int64_t merge);
// 2-D rotary angles: cat(row·inv_freq, col·inv_freq) with
// inv_freq = theta^(-arange(0, Dhv/2, 2) / (Dhv/2)), then cat(emb, emb).
// Returns (cos, sin) each [N, Dhv] float32.
std::pair<torch::Tensor, torch::Tensor> vision_rotary(const std::vector<Grid>& grids, int64_t merge, int64_t head_dim,
                                                      const torch::Device& device, double theta = 10000);

struct VisionAttentionImpl : torch::nn::Module {
  VisionAttentionImpl(const VisionConfig& c, const torch::TensorOptions& options);
  // x [N, Dv]; cos/sin [N, Dhv]; frames: patch count of each frame (attention
  // stays inside a frame) -> [N, Dv]
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& cos, const torch::Tensor& sin,
                        const std::vector<int64_t>& frames);
  int64_t heads;
  Linear qkv{nullptr};   // [3·Dv, Dv] + bias; rows q | k | v
  Linear proj{nullptr};  // [Dv, Dv] + bias
};
TORCH_MODULE(VisionAttention);

struct VisionMlpImpl : torch::nn::Module {
  VisionMlpImpl(const VisionConfig& c, const torch::TensorOptions& options);
  torch::Tensor forward(const torch::Tensor& x);  // [N, Dv] -> [N, Dv]
  bool tanh_gelu;
  Linear linear_fc1{nullptr};  // [I, Dv]
  Linear linear_fc2{nullptr};  // [Dv, I]
};
TORCH_MODULE(VisionMlp);

struct VisionBlockImpl : torch::nn::Module {
  VisionBlockImpl(const VisionConfig& c, const torch::TensorOptions& options);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& cos, const torch::Tensor& sin,
                        const std::vector<int64_t>& frames);
  LayerNorm norm1{nullptr}, norm2{nullptr};  // [Dv]
  VisionAttention attn{nullptr};
  VisionMlp mlp{nullptr};
};
TORCH_MODULE(VisionBlock);

// m² consecutive patches -> one token. Post-shuffle (DeepStack): LayerNorm
// over the merged m²·Dv vector; pre-shuffle (final merger): over each patch.
struct PatchMergerImpl : torch::nn::Module {
  PatchMergerImpl(const VisionConfig& c, bool postshuffle_norm, const torch::TensorOptions& options);
  torch::Tensor forward(const torch::Tensor& x);  // [N, Dv] -> [M, Do]
  bool postshuffle;
  int64_t merged_dim;          // m²·Dv
  LayerNorm norm{nullptr};     // [m²·Dv] or [Dv]
  Linear linear_fc1{nullptr};  // [m²·Dv, m²·Dv]
  Linear linear_fc2{nullptr};  // [Do, m²·Dv]
};
TORCH_MODULE(PatchMerger);

struct VisionOutput {
  torch::Tensor embeds;                  // [M, Do] final merger
  std::vector<torch::Tensor> deepstack;  // one [M, Do] per tap, in tap order
};

struct VisionModelImpl : torch::nn::Module {
  VisionModelImpl(const VisionConfig& c, const torch::TensorOptions& options);
  // pixel_values [N, P] (any float dtype), one grid per image.
  VisionOutput forward(const torch::Tensor& pixel_values, const std::vector<Grid>& grids);
  // pixels [N, P] in the weight's dtype -> [N, Dv]: the linear map (fast path),
  // or with exact_patch_embed the Conv3d transformers runs (the reference).
  torch::Tensor embed_patches(const torch::Tensor& pixels);

  VisionConfig config;
  // The Conv3d instead of the equivalent linear map: identical sums, added in
  // another order, so in bf16 about 1 output in 4000 differs by one rounding
  // step and LayerNorm spreads it. About 3x slower on CPU: for parity dumps.
  bool exact_patch_embed = false;
  std::shared_ptr<torch::nn::Module> patch_embed;  // holds proj.weight [Dv, 3, 2, 16, 16], proj.bias [Dv]
  Linear patch_proj{nullptr};                      // = patch_embed.proj, the Conv3d as a linear map
  Embedding pos_embed{nullptr};                    // [S², Dv]
  torch::nn::ModuleList blocks{nullptr};           // depth VisionBlock
  PatchMerger merger{nullptr};
  torch::nn::ModuleList deepstack_merger_list{nullptr};  // one PatchMerger per tap
};
TORCH_MODULE(VisionModel);

}  // namespace sensvla::vlm
