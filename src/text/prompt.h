// The policy's prompt in the Qwen3-VL chat layout, as ids:
//
//   <|im_start|>user\n
//   <|vision_start|> <|image_pad|> x N_front <|vision_end|>   (if the front view is present)
//   <|vision_start|> <|image_pad|> x N_rear  <|vision_end|>   (if the rear view is present)
//   TASK<|im_end|>\n<|im_start|>assistant\n
//
// N = t * (h / merge) * (w / merge) for a view's patch grid [t, h, w] (16-px
// patches, merge 2): a 448x448 image has grid [1, 28, 28] and 196 tokens.
// The image embeddings later replace the <|image_pad|> positions in order,
// so the builder returns where each view's pads are.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "text/tokenizer.h"

namespace sensvla::text {

// A camera view's patch grid, as grid_thw from the image preprocessor.
struct ViewGrid {
  int64_t t = 1;
  int64_t h = 0;  // patches of 16 px, a multiple of merge
  int64_t w = 0;
};

// Half-open range [begin, end) of positions in VlaPrompt::ids.
struct TokenRange {
  size_t begin = 0;
  size_t end = 0;
  size_t size() const { return end - begin; }
};

struct VlaPrompt {
  std::vector<int32_t> ids;
  std::optional<TokenRange> front;  // the front view's <|image_pad|> positions
  std::optional<TokenRange> rear;
};

struct PromptOptions {
  int64_t spatial_merge = 2;  // vision_config.spatial_merge_size of the checkpoint
};

// Builds the prompt. An absent view (nullopt: camera missing) leaves its
// whole vision block out. Throws BadInput if the task text contains an added
// token (it would shift the image positions) or a grid is not divisible by
// the merge size.
VlaPrompt build_vla_prompt(const Tokenizer& tokenizer, std::string_view task, const std::optional<ViewGrid>& front,
                           const std::optional<ViewGrid>& rear, const PromptOptions& options = {});

// The same prompt as text (image pads spelled out), which encode() turns into
// the same ids; for tests and for logging what the model saw.
std::string render_vla_prompt(std::string_view task, const std::optional<ViewGrid>& front,
                              const std::optional<ViewGrid>& rear, const PromptOptions& options = {});

// Number of <|image_pad|> tokens for a grid (validates divisibility).
int64_t image_token_count(const ViewGrid& grid, const PromptOptions& options = {});

}  // namespace sensvla::text
