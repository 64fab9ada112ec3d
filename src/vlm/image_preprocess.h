// Image preprocessing of Qwen2/3-VL, from decoded RGB bytes to the vision
// tower's input: smart_resize to a multiple of 32 inside the pixel budget,
// bicubic resize, rescale + normalise, patchify into merge-block order.
// Decoding (JPEG/PNG) happens elsewhere: this target links no image library.
//
// Legend: H, W pixels; gh = H/16, gw = W/16 patches; P = 3·2·16·16 = 1536.
#pragma once

#include <torch/types.h>

#include <utility>
#include <vector>

#include "vlm/qwen3vl_config.h"
#include "vlm/vision.h"

namespace sensvla::vlm {

// (h', w') as transformers' smart_resize: each side rounded to a multiple of
// `factor` (Python round, ties to even; a side below factor / 2 rounds to 0),
// then scaled down (floor, at least `factor`) to fit max_pixels or up (ceil)
// to reach min_pixels, keeping the aspect ratio. Any side >= 1 is accepted;
// BadInput for an aspect ratio above 200. (qwen-vl-utils' copy differs on
// extreme shapes: it lifts each rounded side to `factor` before comparing
// with min_pixels.)
std::pair<int64_t, int64_t> smart_resize(int64_t height, int64_t width, int64_t factor, int64_t min_pixels,
                                         int64_t max_pixels);

// Antialiased bicubic resize of uint8 RGB [H, W, 3] to [height, width, 3]
// uint8, the kernel torchvision's resize runs on a uint8 CPU tensor; the
// image itself when the size is unchanged.
torch::Tensor resize_bicubic(const torch::Tensor& rgb, int64_t height, int64_t width);
// uint8 [H, W, 3] -> float32 [3, H, W]: (x - mean / rescale) / (std / rescale).
torch::Tensor normalize_pixels(const torch::Tensor& rgb, const ImageConfig& config);

struct PreprocessedImage {
  torch::Tensor pixel_values;  // [gh·gw·gt, P] float32, merge-block order
  Grid grid;                   // (gt, gh, gw)
};

// rgb [H, W, 3] uint8. `max_pixels` overrides the preprocessor's budget when
// positive (the per-view budget of VlmConfig::image_max_pixels).
PreprocessedImage preprocess_image(const torch::Tensor& rgb, const ImageConfig& config, int64_t max_pixels = 0);

// Normalised image [3, H', W'] float32 -> pixel_values; a still image is
// repeated over the temporal patch.
torch::Tensor patchify(const torch::Tensor& image, const ImageConfig& config);
// Inverse of patchify (first frame): [N, P] + grid -> [3, gh·16, gw·16].
torch::Tensor unpatchify(const torch::Tensor& pixel_values, const Grid& grid, const ImageConfig& config);

// Several views in order: pixel_values concatenated, one grid each.
struct PreprocessedViews {
  torch::Tensor pixel_values;  // [sum N, P]
  std::vector<Grid> grids;
};
PreprocessedViews preprocess_views(const std::vector<torch::Tensor>& rgb_views, const ImageConfig& config,
                                   int64_t max_pixels = 0);

}  // namespace sensvla::vlm
