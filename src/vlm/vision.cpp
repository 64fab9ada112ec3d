// Vision tower forward, in the order of qwen3-vl.md "Vision encoder":
// patch embedding, interpolated position embedding, rotary blocks with
// DeepStack taps, final merger.
#include "vlm/vision.h"

#include <cmath>

#include "core/torch_compat.h"
#include "vlm/decoder.h"  // rotate_half

namespace sensvla::vlm {
namespace {

void check_grid(const Grid& g, int64_t merge) {
  TORCH_CHECK(g[0] >= 1 && g[1] >= merge && g[2] >= merge && g[1] % merge == 0 && g[2] % merge == 0, "grid_thw (", g[0],
              ", ", g[1], ", ", g[2], "): h and w must be positive multiples of ", merge);
}

// [h, w, ...] laid out row-major over the patch grid -> merge-block order.
torch::Tensor to_merge_order(const torch::Tensor& x, int64_t h, int64_t w, int64_t m) {
  auto rest = x.sizes().slice(2).vec();
  std::vector<int64_t> shape = {h / m, m, w / m, m};
  shape.insert(shape.end(), rest.begin(), rest.end());
  std::vector<int64_t> perm = {0, 2, 1, 3};
  for (size_t i = 0; i < rest.size(); ++i) perm.push_back(static_cast<int64_t>(4 + i));
  std::vector<int64_t> flat = {h * w};
  flat.insert(flat.end(), rest.begin(), rest.end());
  return x.reshape(shape).permute(perm).reshape(flat);
}

}  // namespace

torch::Tensor interpolate_pos_embed(const torch::Tensor& table, const std::vector<Grid>& grids, int64_t merge) {
  int64_t side = std::llround(std::sqrt(static_cast<double>(table.size(0))));
  TORCH_CHECK(side * side == table.size(0), "pos_embed: expected a square table, found ", table.size(0), " rows");
  // Bilinear with align_corners: the source coordinate of patch row r of h is
  // r (S - 1) / max(h - 1, 1), computed in float32 as transformers does
  // (closed form, not linspace, whose rounding differs in the last bit).
  auto axis = [&](int64_t n) {  // -> taps [n, 2] int64, weights [n, 2] float32
    auto src = torch::arange(n, torch::kInt64).to(torch::kFloat32) * static_cast<double>(side - 1) /
               static_cast<double>(std::max<int64_t>(n - 1, 1));
    auto floor = src.floor();
    auto offsets = torch::arange(0, 2, torch::kInt64);
    auto taps = (floor.to(torch::kInt64).unsqueeze(1) + offsets).clamp(0, side - 1);
    auto distance = (src.unsqueeze(1) - floor.unsqueeze(1) - offsets).abs();
    return std::pair{taps, (1 - distance).clamp_min(0)};
  };
  std::vector<torch::Tensor> index_parts, weight_parts;
  for (const auto& g : grids) {
    check_grid(g, merge);
    auto [ht, hw] = axis(g[1]);
    auto [wt, ww] = axis(g[2]);
    // The four corners (floor, floor), (floor, ceil), (ceil, floor), (ceil, ceil): [h, w, 4].
    auto index = (ht.view({g[1], 1, 2, 1}) * side + wt.view({1, g[2], 1, 2})).reshape({g[1], g[2], 4});
    auto weight = (hw.view({g[1], 1, 2, 1}) * ww.view({1, g[2], 1, 2})).reshape({g[1], g[2], 4});
    index_parts.push_back(to_merge_order(index, g[1], g[2], merge).repeat({g[0], 1}));
    weight_parts.push_back(to_merge_order(weight, g[1], g[2], merge).repeat({g[0], 1}));
  }
  auto index = torch::cat(index_parts, 0).to(table.device());    // [N, 4]
  auto weight = torch::cat(weight_parts, 0).to(table.device());  // [N, 4] float32
  // Gathered rows times float32 weights: summed in float32 whatever the table's
  // dtype, cast back by the caller.
  return (torch::embedding(table, index) * weight.unsqueeze(-1)).sum(1);  // [N, Dv] float32
}

torch::Tensor patch_coordinates(const std::vector<Grid>& grids, int64_t merge) {
  std::vector<torch::Tensor> parts;
  for (const auto& g : grids) {
    check_grid(g, merge);
    auto rows = torch::arange(g[1], torch::kInt64).view({-1, 1}).expand({g[1], g[2]});
    auto cols = torch::arange(g[2], torch::kInt64).view({1, -1}).expand({g[1], g[2]});
    auto rc = torch::stack({rows, cols}, -1);  // [h, w, 2] row-major
    parts.push_back(to_merge_order(rc, g[1], g[2], merge).repeat({g[0], 1}));
  }
  return torch::cat(parts, 0);
}

std::pair<torch::Tensor, torch::Tensor> vision_rotary(const std::vector<Grid>& grids, int64_t merge, int64_t head_dim,
                                                      const torch::Device& device, double theta) {
  int64_t dim = head_dim / 2;  // half the head rotates with the row, half with the column
  auto inv_freq = 1.0 / torch::pow(theta, torch::arange(0, dim, 2, torch::kInt64).to(torch::kFloat32) / dim);
  auto coords = patch_coordinates(grids, merge).to(torch::kFloat32);                 // [N, 2]
  auto emb = (coords.unsqueeze(-1) * inv_freq.view({1, 1, -1})).reshape({-1, dim});  // [N, Dhv/2]: rows | cols
  emb = torch::cat({emb, emb}, -1).to(device);                                       // [N, Dhv]
  return {emb.cos(), emb.sin()};
}

VisionAttentionImpl::VisionAttentionImpl(const VisionConfig& c, const torch::TensorOptions& o) : heads(c.num_heads) {
  qkv = register_module("qkv", Linear(c.hidden_size, 3 * c.hidden_size, true, o));
  proj = register_module("proj", Linear(c.hidden_size, c.hidden_size, true, o));
}

torch::Tensor VisionAttentionImpl::forward(const torch::Tensor& x, const torch::Tensor& cos, const torch::Tensor& sin,
                                           const std::vector<int64_t>& frames) {
  int64_t n = x.size(0), d = x.size(1), dh = d / heads;
  auto parts = qkv(x).view({n, 3, heads, dh}).unbind(1);  // 3 x [N, Hv, Dhv]
  // Rotary in float32, as the reference does, then back to the model dtype.
  auto rotate = [&](const torch::Tensor& t) {
    auto f = t.to(torch::kFloat32);
    auto c = cos.unsqueeze(1), s = sin.unsqueeze(1);
    return (f * c + rotate_half(f) * s).to(x.scalar_type());
  };
  auto q = rotate(parts[0]), k = rotate(parts[1]), v = parts[2];
  double scale = std::pow(static_cast<double>(dh), -0.5);  // head_dim**-0.5, as transformers
  bool equal = std::all_of(frames.begin(), frames.end(), [&](int64_t f) { return f == frames[0]; });
  torch::Tensor out;
  if (equal) {  // one batched call: [F, Hv, L, Dhv]
    int64_t f = static_cast<int64_t>(frames.size()), l = frames[0];
    auto batch = [&](const torch::Tensor& t) { return t.view({f, l, heads, dh}).transpose(1, 2); };
    out = compat::attention(batch(q), batch(k), batch(v), std::nullopt, false, scale).transpose(1, 2).reshape({n, d});
  } else {
    std::vector<torch::Tensor> outs;
    int64_t at = 0;
    for (int64_t l : frames) {
      auto one = [&](const torch::Tensor& t) { return t.narrow(0, at, l).transpose(0, 1).unsqueeze(0); };
      outs.push_back(compat::attention(one(q), one(k), one(v), std::nullopt, false, scale)[0].transpose(0, 1));
      at += l;
    }
    out = torch::cat(outs, 0).reshape({n, d});
  }
  return proj(out);
}

VisionMlpImpl::VisionMlpImpl(const VisionConfig& c, const torch::TensorOptions& o)
    : tanh_gelu(c.hidden_act == "gelu_pytorch_tanh") {
  linear_fc1 = register_module("linear_fc1", Linear(c.hidden_size, c.intermediate_size, true, o));
  linear_fc2 = register_module("linear_fc2", Linear(c.intermediate_size, c.hidden_size, true, o));
}

torch::Tensor VisionMlpImpl::forward(const torch::Tensor& x) {
  return linear_fc2(torch::gelu(linear_fc1(x), tanh_gelu ? "tanh" : "none"));
}

VisionBlockImpl::VisionBlockImpl(const VisionConfig& c, const torch::TensorOptions& o) {
  norm1 = register_module("norm1", LayerNorm(c.hidden_size, 1e-6, o));
  norm2 = register_module("norm2", LayerNorm(c.hidden_size, 1e-6, o));
  attn = register_module("attn", VisionAttention(c, o));
  mlp = register_module("mlp", VisionMlp(c, o));
}

torch::Tensor VisionBlockImpl::forward(const torch::Tensor& x, const torch::Tensor& cos, const torch::Tensor& sin,
                                       const std::vector<int64_t>& frames) {
  auto h = x + attn(norm1(x), cos, sin, frames);
  return h + mlp(norm2(h));
}

PatchMergerImpl::PatchMergerImpl(const VisionConfig& c, bool postshuffle_norm, const torch::TensorOptions& o)
    : postshuffle(postshuffle_norm), merged_dim(c.hidden_size * c.merge_unit()) {
  norm = register_module("norm", LayerNorm(postshuffle ? merged_dim : c.hidden_size, 1e-6, o));
  linear_fc1 = register_module("linear_fc1", Linear(merged_dim, merged_dim, true, o));
  linear_fc2 = register_module("linear_fc2", Linear(merged_dim, c.out_hidden_size, true, o));
}

torch::Tensor PatchMergerImpl::forward(const torch::Tensor& x) {
  auto h = postshuffle ? norm(x.reshape({-1, merged_dim})) : norm(x).reshape({-1, merged_dim});
  // The mergers use the exact (erf) GELU, unlike the blocks.
  return linear_fc2(torch::gelu(linear_fc1(h)));
}

VisionModelImpl::VisionModelImpl(const VisionConfig& c, const torch::TensorOptions& o) : config(c) {
  patch_embed = register_module("patch_embed", std::make_shared<torch::nn::Module>());
  patch_proj = patch_embed->register_module(
      "proj",
      Linear(c.patch_dim(), c.hidden_size, true, o,
             std::vector<int64_t>{c.hidden_size, c.in_channels, c.temporal_patch_size, c.patch_size, c.patch_size}));
  pos_embed = register_module("pos_embed", Embedding(c.num_position_embeddings, c.hidden_size, o));
  blocks = register_module("blocks", torch::nn::ModuleList());
  for (int64_t i = 0; i < c.depth; ++i) blocks->push_back(VisionBlock(c, o));
  merger = register_module("merger", PatchMerger(c, false, o));
  deepstack_merger_list = register_module("deepstack_merger_list", torch::nn::ModuleList());
  for (size_t i = 0; i < c.deepstack_visual_indexes.size(); ++i)
    deepstack_merger_list->push_back(PatchMerger(c, true, o));
}

torch::Tensor VisionModelImpl::embed_patches(const torch::Tensor& pixels) {
  if (!exact_patch_embed) return patch_proj(pixels);
  // transformers' Conv3d with kernel = stride = one patch: the same sums,
  // accumulated in the convolution's order.
  const auto& w = patch_proj->weight;  // [Dv, C, T, p, p]
  auto x = pixels.view({-1, w.size(1), w.size(2), w.size(3), w.size(4)});
  return torch::conv3d(x, w, patch_proj->bias, {w.size(2), w.size(3), w.size(4)}).view({-1, w.size(0)});
}

VisionOutput VisionModelImpl::forward(const torch::Tensor& pixel_values, const std::vector<Grid>& grids) {
  int64_t m = config.spatial_merge_size, total = 0;
  std::vector<int64_t> frames;
  for (const auto& g : grids) {
    check_grid(g, m);
    total += g[0] * g[1] * g[2];
    for (int64_t t = 0; t < g[0]; ++t) frames.push_back(g[1] * g[2]);
  }
  TORCH_CHECK(pixel_values.dim() == 2 && pixel_values.size(0) == total && pixel_values.size(1) == config.patch_dim(),
              "pixel_values: expected [", total, ", ", config.patch_dim(), "] for the given grids, found ",
              pixel_values.sizes());
  auto dtype = patch_proj->weight.scalar_type();
  auto x = embed_patches(pixel_values.to(patch_proj->weight.device(), dtype));  // [N, Dv]
  x = x + interpolate_pos_embed(pos_embed->weight, grids, m).to(dtype);
  auto [cos, sin] = vision_rotary(grids, m, config.head_dim(), x.device(), config.rope_theta);

  VisionOutput out;
  size_t tap = 0;
  for (int64_t i = 0; i < config.depth; ++i) {
    x = blocks[i]->as<VisionBlock>()->forward(x, cos, sin, frames);
    if (tap < config.deepstack_visual_indexes.size() && config.deepstack_visual_indexes[tap] == i) {
      out.deepstack.push_back(deepstack_merger_list[tap]->as<PatchMerger>()->forward(x));
      ++tap;
    }
  }
  out.embeds = merger(x);
  return out;
}

}  // namespace sensvla::vlm
