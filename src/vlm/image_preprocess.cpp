// smart_resize, bicubic resize, normalisation and (un)patchify, each the
// operation transformers' default (torchvision) Qwen2VLImageProcessor runs,
// so that pixel_values come out bit-identical. The patch
// layout is the reference processor's: (gt, T, C, gh/m, m, p, gw/m, m, p)
// permuted to (gt, gh/m, gw/m, m, m, C, T, p, p), so that one row holds one
// patch as (C, T, py, px) and rows come in merge-block order.
#include "vlm/image_preprocess.h"

#include <torch/nn/functional/upsampling.h>

#include <cfenv>
#include <cmath>

#include "core/error.h"

namespace sensvla::vlm {

std::pair<int64_t, int64_t> smart_resize(int64_t height, int64_t width, int64_t factor, int64_t min_pixels,
                                         int64_t max_pixels) {
  if (height < 1 || width < 1)
    throw_bad_input("image " + std::to_string(width) + "x" + std::to_string(height) + ": empty");
  double h = static_cast<double>(height), w = static_cast<double>(width), f = static_cast<double>(factor);
  if (std::max(h, w) / std::min(h, w) > 200)
    throw_bad_input("image " + std::to_string(width) + "x" + std::to_string(height) +
                    ": aspect ratio must be at most 200");
  // A side below factor / 2 rounds to 0 here, like transformers': the area
  // is then below min_pixels (> 0) and the image is scaled up below.
  // Python's round() rounds halves to even; nearbyint does the same in the
  // default rounding mode, std::round would not.
  std::fesetround(FE_TONEAREST);
  auto h_bar = static_cast<int64_t>(std::nearbyint(h / f)) * factor;
  auto w_bar = static_cast<int64_t>(std::nearbyint(w / f)) * factor;
  if (h_bar * w_bar > max_pixels) {
    double beta = std::sqrt(h * w / static_cast<double>(max_pixels));
    h_bar = std::max(factor, static_cast<int64_t>(std::floor(h / beta / f)) * factor);
    w_bar = std::max(factor, static_cast<int64_t>(std::floor(w / beta / f)) * factor);
  } else if (h_bar * w_bar < min_pixels) {
    double beta = std::sqrt(static_cast<double>(min_pixels) / (h * w));
    h_bar = static_cast<int64_t>(std::ceil(h * beta / f)) * factor;
    w_bar = static_cast<int64_t>(std::ceil(w * beta / f)) * factor;
  }
  return {h_bar, w_bar};
}

torch::Tensor patchify(const torch::Tensor& image, const ImageConfig& c) {
  TORCH_CHECK(image.dim() == 3 && image.size(0) == 3, "patchify: expected [3, H, W], found ", image.sizes());
  int64_t p = c.patch_size, m = c.merge_size, tp = c.temporal_patch_size;
  int64_t gh = image.size(1) / p, gw = image.size(2) / p;
  TORCH_CHECK(gh * p == image.size(1) && gw * p == image.size(2) && gh % m == 0 && gw % m == 0,
              "patchify: H and W must be multiples of ", p * m, ", found ", image.sizes());
  auto frames = image.unsqueeze(0).expand({tp, 3, image.size(1), image.size(2)});  // a still image, tp frames
  auto x = frames.reshape({1, tp, 3, gh / m, m, p, gw / m, m, p});
  x = x.permute({0, 3, 6, 4, 7, 2, 1, 5, 8});
  return x.reshape({gh * gw, 3 * tp * p * p}).contiguous();
}

torch::Tensor unpatchify(const torch::Tensor& pixel_values, const Grid& grid, const ImageConfig& c) {
  int64_t p = c.patch_size, m = c.merge_size, tp = c.temporal_patch_size;
  int64_t gh = grid[1], gw = grid[2];
  TORCH_CHECK(grid[0] == 1 && pixel_values.dim() == 2 && pixel_values.size(0) == gh * gw &&
                  pixel_values.size(1) == 3 * tp * p * p,
              "unpatchify: pixel_values ", pixel_values.sizes(), " do not match grid (", grid[0], ", ", gh, ", ", gw,
              ")");
  // Axes after view: (gt, gh/m, gw/m, m, m, C, T, p, p); invert the permutation.
  auto x = pixel_values.view({1, gh / m, gw / m, m, m, 3, tp, p, p});
  x = x.permute({0, 6, 5, 1, 3, 7, 2, 4, 8});  // (gt, T, C, gh/m, m, p, gw/m, m, p)
  return x.reshape({tp, 3, gh * p, gw * p})[0].contiguous();
}

torch::Tensor resize_bicubic(const torch::Tensor& rgb, int64_t height, int64_t width) {
  TORCH_CHECK(rgb.dim() == 3 && rgb.size(2) == 3 && rgb.scalar_type() == torch::kUInt8,
              "resize_bicubic: expected uint8 [H, W, 3], found ", rgb.sizes());
  if (rgb.size(0) == height && rgb.size(1) == width) return rgb;
  namespace F = torch::nn::functional;
  // torchvision's resize of a uint8 CPU image: LibTorch's native uint8
  // antialiased bicubic kernel on the contiguous [1, 3, H, W] tensor (no
  // float round trip, whose rounding differs).
  auto x = rgb.permute({2, 0, 1}).contiguous().unsqueeze(0);
  x = F::interpolate(x, F::InterpolateFuncOptions()
                            .size(std::vector<int64_t>{height, width})
                            .mode(torch::kBicubic)
                            .align_corners(false)
                            .antialias(true));
  return x[0].permute({1, 2, 0});
}

torch::Tensor normalize_pixels(const torch::Tensor& rgb, const ImageConfig& c) {
  // transformers' fused rescale + normalise: mean and std are scaled by
  // 1 / rescale_factor in float32, then (x - mean') / std' in float32.
  float inverse = static_cast<float>(1.0 / c.rescale_factor);
  std::vector<float> mean(3), std(3);
  for (size_t i = 0; i < 3; ++i) {
    mean[i] = static_cast<float>(c.image_mean[i]) * inverse;
    std[i] = static_cast<float>(c.image_std[i]) * inverse;
  }
  auto m = torch::tensor(mean, torch::kFloat32).view({3, 1, 1});
  auto s = torch::tensor(std, torch::kFloat32).view({3, 1, 1});
  return (rgb.permute({2, 0, 1}).to(torch::kFloat32) - m) / s;  // [3, H, W]
}

PreprocessedImage preprocess_image(const torch::Tensor& rgb, const ImageConfig& c, int64_t max_pixels) {
  if (rgb.dim() != 3 || rgb.size(2) != 3 || rgb.scalar_type() != torch::kUInt8)
    throw_bad_input("image: expected uint8 RGB [H, W, 3], found " + std::string(c10::toString(rgb.scalar_type())) +
                    " " + c10::str(rgb.sizes()));
  int64_t budget = max_pixels > 0 ? max_pixels : c.max_pixels;
  auto [h, w] = smart_resize(rgb.size(0), rgb.size(1), c.factor(), std::min(c.min_pixels, budget), budget);
  auto normalised = normalize_pixels(resize_bicubic(rgb, h, w), c);  // [3, H', W']
  return {patchify(normalised, c), Grid{1, h / c.patch_size, w / c.patch_size}};
}

PreprocessedViews preprocess_views(const std::vector<torch::Tensor>& rgb_views, const ImageConfig& c,
                                   int64_t max_pixels) {
  PreprocessedViews out;
  std::vector<torch::Tensor> parts;
  for (const auto& view : rgb_views) {
    auto one = preprocess_image(view, c, max_pixels);
    parts.push_back(one.pixel_values);
    out.grids.push_back(one.grid);
  }
  out.pixel_values =
      parts.empty() ? torch::zeros({0, 3 * c.temporal_patch_size * c.patch_size * c.patch_size}) : torch::cat(parts, 0);
  return out;
}

}  // namespace sensvla::vlm
