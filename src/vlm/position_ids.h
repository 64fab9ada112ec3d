// Sequence layout for the decoder: the chat prompt around the views, and the
// 3-D (t, h, w) MRoPE position ids of a mixed image/text sequence.
//
// Positions (qwen3-vl.md "Position ids"): a text token at running position s
// gets (s, s, s) and advances s by one. The k-th token of an image whose
// merged grid is gh × gw (gt frames) gets (s + k / (gh·gw), s + r, s + c)
// with r, c its merged row and column; after the image, s advances by
// max(gt, gh, gw). Any number of images, each a run of <|image_pad|>
// tokens of exactly its size, in the order of `grids`.
//
// Legend: T tokens; grids in 16-px patches, merged by m = 2.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <vector>

#include "vlm/vision.h"

namespace sensvla::vlm {

// Token ids of the Qwen2/Qwen3 vocabulary used by the chat template. The
// role words are ordinary BPE tokens ("user" 872, "assistant" 77091, "\n"
// 198 in tokenizer.json); the rest are the config's special ids.
struct PromptTokens {
  int64_t im_start = 151644;
  int64_t im_end = 151645;
  int64_t vision_start = 151652;
  int64_t vision_end = 151653;
  int64_t image_pad = 151655;
  int64_t user = 872;
  int64_t assistant = 77091;
  int64_t newline = 198;
};

// <|im_start|>user\n {<|vision_start|><|image_pad|>×n_i<|vision_end|>} TEXT
// <|im_end|>\n<|im_start|>assistant\n, with n_i = merged tokens of view i.
// No views is valid (a text-only prompt: how absent cameras are handled).
std::vector<int64_t> build_prompt_ids(const std::vector<int64_t>& text_ids, const std::vector<Grid>& grids,
                                      int64_t merge, const PromptTokens& tokens = {});

struct RopeIndex {
  torch::Tensor position_ids;  // [3, T] int64
  int64_t next = 0;            // the running position after the last token
};

// BadInput when the <|image_pad|> runs do not match `grids` in number or size.
RopeIndex rope_index(const std::vector<int64_t>& ids, const std::vector<Grid>& grids, int64_t merge,
                     int64_t image_token_id);

}  // namespace sensvla::vlm
