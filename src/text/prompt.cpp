// The prompt is assembled from pieces rather than by encoding the rendered
// string: special tokens are pushed as ids and only the plain fragments go
// through BPE, which is exact because added tokens always end a section
// (tests check it against encode(render_vla_prompt(...))).
#include "text/prompt.h"

#include "core/error.h"

namespace sensvla::text {
namespace {

struct SpecialIds {
  int32_t im_start, im_end, vision_start, vision_end, image_pad;
};

int32_t required_id(const Tokenizer& tokenizer, const char* content) {
  int32_t id = tokenizer.added_token_id(content);
  if (id < 0) throw_bad_input(std::string("prompt: tokenizer has no added token ") + content);
  return id;
}

SpecialIds special_ids(const Tokenizer& tokenizer) {
  return {required_id(tokenizer, "<|im_start|>"), required_id(tokenizer, "<|im_end|>"),
          required_id(tokenizer, "<|vision_start|>"), required_id(tokenizer, "<|vision_end|>"),
          required_id(tokenizer, "<|image_pad|>")};
}

void append(std::vector<int32_t>* ids, const std::vector<int32_t>& more) {
  ids->insert(ids->end(), more.begin(), more.end());
}

TokenRange append_view(const SpecialIds& s, int64_t pads, std::vector<int32_t>* ids) {
  ids->push_back(s.vision_start);
  TokenRange range{ids->size(), ids->size() + static_cast<size_t>(pads)};
  ids->insert(ids->end(), static_cast<size_t>(pads), s.image_pad);
  ids->push_back(s.vision_end);
  return range;
}

}  // namespace

int64_t image_token_count(const ViewGrid& grid, const PromptOptions& options) {
  const int64_t m = options.spatial_merge;
  if (m <= 0 || grid.t <= 0 || grid.h <= 0 || grid.w <= 0 || grid.h % m != 0 || grid.w % m != 0) {
    throw_bad_input("prompt: view grid [" + std::to_string(grid.t) + ", " + std::to_string(grid.h) + ", " +
                    std::to_string(grid.w) + "] must be positive with h and w multiples of the merge size " +
                    std::to_string(m));
  }
  return grid.t * (grid.h / m) * (grid.w / m);
}

VlaPrompt build_vla_prompt(const Tokenizer& tokenizer, std::string_view task, const std::optional<ViewGrid>& front,
                           const std::optional<ViewGrid>& rear, const PromptOptions& options) {
  for (const auto& section : tokenizer.split_added_tokens(task)) {
    if (section.added_id >= 0) {
      throw_bad_input("prompt: task text contains the control token " + std::string(section.text) + " at byte " +
                      std::to_string(section.text.data() - task.data()));
    }
  }
  const SpecialIds s = special_ids(tokenizer);
  VlaPrompt prompt;
  prompt.ids.push_back(s.im_start);
  append(&prompt.ids, tokenizer.encode("user\n"));
  if (front) prompt.front = append_view(s, image_token_count(*front, options), &prompt.ids);
  if (rear) prompt.rear = append_view(s, image_token_count(*rear, options), &prompt.ids);
  append(&prompt.ids, tokenizer.encode(task));
  prompt.ids.push_back(s.im_end);
  append(&prompt.ids, tokenizer.encode("\n"));
  prompt.ids.push_back(s.im_start);
  append(&prompt.ids, tokenizer.encode("assistant\n"));
  return prompt;
}

std::string render_vla_prompt(std::string_view task, const std::optional<ViewGrid>& front,
                              const std::optional<ViewGrid>& rear, const PromptOptions& options) {
  std::string text = "<|im_start|>user\n";
  for (const auto* view : {&front, &rear}) {
    if (!*view) continue;
    text += "<|vision_start|>";
    for (int64_t i = image_token_count(**view, options); i > 0; --i) text += "<|image_pad|>";
    text += "<|vision_end|>";
  }
  text.append(task);
  text += "<|im_end|>\n<|im_start|>assistant\n";
  return text;
}

}  // namespace sensvla::text
