// Shared fixtures of the vlm tests: a tiny random checkpoint in a scratch
// directory and a deterministic two-view + prompt + state input.
#pragma once

#include <ATen/CPUGeneratorImpl.h>

#include <string>
#include <vector>

#include "test_util.h"
#include "vlm/image_preprocess.h"
#include "vlm/model.h"
#include "vlm/position_ids.h"
#include "vlm/random_checkpoint.h"

namespace sensvla::vlm::testing {

inline std::string write_tiny(const std::string& dir, RandomCheckpointOptions options = {}, int64_t layers = 4) {
  write_random_checkpoint(dir, tiny_qwen3vl_config(layers), options);
  return dir;
}

inline torch::Tensor random_rgb(int64_t h, int64_t w, uint64_t seed) {
  auto gen = at::detail::createCPUGenerator(seed);
  return torch::randint(0, 256, {h, w, 3}, gen, torch::kInt64).to(torch::kUInt8);
}

// Views of the given sizes, a text of `text_tokens` ordinary ids, and a state.
inline BackboneInput sample_input(const Qwen3VLConfig& c, const std::vector<std::pair<int64_t, int64_t>>& views,
                                  int64_t text_tokens, uint64_t seed, bool state = true) {
  std::vector<torch::Tensor> rgb;
  for (size_t i = 0; i < views.size(); ++i) rgb.push_back(random_rgb(views[i].first, views[i].second, seed + i));
  auto pre = preprocess_views(rgb, c.image);
  std::vector<int64_t> text;
  for (int64_t i = 0; i < text_tokens; ++i)
    text.push_back(1000 + static_cast<int64_t>((seed * 7919 + i * 104729) % 50000));
  BackboneInput in;
  in.ids = {build_prompt_ids(text, pre.grids, c.vision.spatial_merge_size)};
  in.pixel_values = pre.pixel_values;
  in.grids = pre.grids;
  if (state) {
    auto gen = at::detail::createCPUGenerator(seed + 99);
    in.state = torch::randn({1, kStateDim}, gen, torch::kFloat32);
  }
  return in;
}

}  // namespace sensvla::vlm::testing
