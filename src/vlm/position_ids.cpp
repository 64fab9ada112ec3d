// Chat prompt layout and MRoPE position ids (see position_ids.h).
#include "vlm/position_ids.h"

#include <algorithm>

#include "core/error.h"

namespace sensvla::vlm {

std::vector<int64_t> build_prompt_ids(const std::vector<int64_t>& text_ids, const std::vector<Grid>& grids,
                                      int64_t merge, const PromptTokens& t) {
  std::vector<int64_t> ids = {t.im_start, t.user, t.newline};
  for (const auto& g : grids) {
    int64_t n = g[0] * (g[1] / merge) * (g[2] / merge);
    ids.push_back(t.vision_start);
    ids.insert(ids.end(), static_cast<size_t>(n), t.image_pad);
    ids.push_back(t.vision_end);
  }
  ids.insert(ids.end(), text_ids.begin(), text_ids.end());
  for (int64_t id : {t.im_end, t.newline, t.im_start, t.assistant, t.newline}) ids.push_back(id);
  return ids;
}

RopeIndex rope_index(const std::vector<int64_t>& ids, const std::vector<Grid>& grids, int64_t merge,
                     int64_t image_token_id) {
  int64_t n = static_cast<int64_t>(ids.size());
  auto pos = torch::empty({3, n}, torch::kInt64);
  auto p = pos.accessor<int64_t, 2>();
  int64_t s = 0;
  size_t image = 0;
  for (int64_t i = 0; i < n;) {
    if (ids[i] != image_token_id) {
      p[0][i] = p[1][i] = p[2][i] = s++;
      ++i;
      continue;
    }
    if (image >= grids.size())
      throw_bad_input("token " + std::to_string(i) + ": <|image_pad|> run beyond the " + std::to_string(grids.size()) +
                      " image(s) given");
    const Grid& g = grids[image++];
    int64_t gh = g[1] / merge, gw = g[2] / merge, per_frame = gh * gw, count = g[0] * per_frame;
    int64_t run = 0;
    while (i + run < n && ids[i + run] == image_token_id && run < count) ++run;
    if (run != count || (i + run < n && ids[i + run] == image_token_id && image >= grids.size()))
      throw_bad_input("token " + std::to_string(i) + ": image " + std::to_string(image - 1) + " has " +
                      std::to_string(count) + " merged tokens but its <|image_pad|> run has " + std::to_string(run) +
                      (run == count ? "+" : ""));
    for (int64_t k = 0; k < count; ++k) {
      int64_t r = (k % per_frame) / gw, c = k % gw;
      p[0][i + k] = s + k / per_frame;
      p[1][i + k] = s + r;
      p[2][i + k] = s + c;
    }
    s += std::max({g[0], gh, gw});
    i += count;
  }
  if (image != grids.size())
    throw_bad_input("prompt has " + std::to_string(image) + " <|image_pad|> run(s) for " +
                    std::to_string(grids.size()) + " image(s)");
  return {pos, s};
}

}  // namespace sensvla::vlm
