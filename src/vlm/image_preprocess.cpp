// smart_resize, bicubic resize, normalisation and (un)patchify. The patch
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
  if (height < factor || width < factor)
    throw_bad_input("image " + std::to_string(width) + "x" + std::to_string(height) +
                    ": each side must be >= " + std::to_string(factor) + " pixels");
  double h = static_cast<double>(height), w = static_cast<double>(width), f = static_cast<double>(factor);
  if (std::max(h, w) / std::min(h, w) > 200)
    throw_bad_input("image " + std::to_string(width) + "x" + std::to_string(height) +
                    ": aspect ratio must be at most 200");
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

PreprocessedImage preprocess_image(const torch::Tensor& rgb, const ImageConfig& c, int64_t max_pixels) {
  if (rgb.dim() != 3 || rgb.size(2) != 3 || rgb.scalar_type() != torch::kUInt8)
    throw_bad_input("image: expected uint8 RGB [H, W, 3], found " + std::string(c10::toString(rgb.scalar_type())) +
                    " " + c10::str(rgb.sizes()));
  int64_t budget = max_pixels > 0 ? max_pixels : c.max_pixels;
  auto [h, w] = smart_resize(rgb.size(0), rgb.size(1), c.factor(), std::min(c.min_pixels, budget), budget);
  auto x = rgb.permute({2, 0, 1}).to(torch::kFloat32).unsqueeze(0);  // [1, 3, H, W]
  if (h != rgb.size(0) || w != rgb.size(1)) {
    namespace F = torch::nn::functional;
    // Antialiased bicubic, like PIL and torchvision's antialias=True; the
    // reference resizes uint8 pixels, so round and clamp back to bytes.
    x = F::interpolate(x, F::InterpolateFuncOptions()
                              .size(std::vector<int64_t>{h, w})
                              .mode(torch::kBicubic)
                              .align_corners(false)
                              .antialias(true));
    x = x.round().clamp(0, 255);
  }
  auto mean = torch::tensor({c.image_mean[0], c.image_mean[1], c.image_mean[2]}, torch::kFloat32).view({3, 1, 1});
  auto std = torch::tensor({c.image_std[0], c.image_std[1], c.image_std[2]}, torch::kFloat32).view({3, 1, 1});
  auto normalised = (x[0] * c.rescale_factor - mean) / std;  // [3, H', W']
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
