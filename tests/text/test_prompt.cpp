// The VLA prompt: layout, image token counts and ranges per camera view, the
// absent-view case, and equality with encoding the rendered prompt text.
#include <gtest/gtest.h>

#include "core/error.h"
#include "text/prompt.h"
#include "text_test_util.h"

namespace sensvla::text {
namespace {

using testing::qwen3;

constexpr int32_t kImStart = 151644, kImEnd = 151645, kVisionStart = 151652, kVisionEnd = 151653, kImagePad = 151655;
const ViewGrid k448{1, 28, 28};  // a 448x448 image: 196 merged tokens

bool all_pads(const VlaPrompt& p, const TokenRange& r) {
  for (size_t i = r.begin; i < r.end; ++i) {
    if (p.ids[i] != kImagePad) return false;
  }
  return true;
}

TEST(VlaPrompt, TwoViewsFrontThenRear) {
  const std::string task = "Load the gravel into the truck.";
  VlaPrompt p = build_vla_prompt(qwen3(), task, k448, ViewGrid{1, 16, 24});
  ASSERT_TRUE(p.front && p.rear);
  EXPECT_EQ(p.front->size(), 196u);
  EXPECT_EQ(p.rear->size(), 96u);  // (16/2) * (24/2)
  EXPECT_TRUE(all_pads(p, *p.front));
  EXPECT_TRUE(all_pads(p, *p.rear));
  // <|im_start|> user \n <|vision_start|> pads...
  EXPECT_EQ(p.ids[0], kImStart);
  EXPECT_EQ(p.front->begin, 4u);
  EXPECT_EQ(p.ids[p.front->begin - 1], kVisionStart);
  EXPECT_EQ(p.ids[p.front->end], kVisionEnd);
  EXPECT_EQ(p.ids[p.front->end + 1], kVisionStart);
  EXPECT_EQ(p.rear->begin, p.front->end + 2);
  EXPECT_EQ(p.ids[p.rear->end], kVisionEnd);
  size_t pads = 0;
  for (int32_t id : p.ids) pads += id == kImagePad;
  EXPECT_EQ(pads, 196u + 96u);
  EXPECT_EQ(p.ids, qwen3().encode(render_vla_prompt(task, k448, ViewGrid{1, 16, 24})));
}

TEST(VlaPrompt, EndsWithTheAssistantPrefix) {
  VlaPrompt p = build_vla_prompt(qwen3(), "stop", k448, k448);
  std::vector<int32_t> tail(p.ids.end() - 6, p.ids.end());
  std::vector<int32_t> expected = qwen3().encode("stop<|im_end|>\n<|im_start|>assistant\n");
  EXPECT_EQ(tail, expected);
  EXPECT_EQ(qwen3().decode(p.ids).substr(0, 33), "<|im_start|>user\n<|vision_start|>");
}

TEST(VlaPrompt, AbsentViewLeavesItsBlockOut) {
  VlaPrompt rear_only = build_vla_prompt(qwen3(), "back up", std::nullopt, k448);
  EXPECT_FALSE(rear_only.front);
  ASSERT_TRUE(rear_only.rear);
  EXPECT_EQ(rear_only.rear->begin, 4u);
  EXPECT_EQ(rear_only.ids, qwen3().encode(render_vla_prompt("back up", std::nullopt, k448)));

  VlaPrompt none = build_vla_prompt(qwen3(), "back up", std::nullopt, std::nullopt);
  EXPECT_FALSE(none.front || none.rear);
  EXPECT_EQ(none.ids, qwen3().encode("<|im_start|>user\nback up<|im_end|>\n<|im_start|>assistant\n"));
  for (int32_t id : none.ids) EXPECT_NE(id, kVisionStart);
}

TEST(VlaPrompt, MultiFrameGridsCountEveryFrame) {
  EXPECT_EQ(image_token_count({2, 28, 28}), 392);
  EXPECT_EQ(image_token_count({1, 2, 2}), 1);
}

TEST(VlaPrompt, RejectsBadGridsAndControlTokensInTheTask) {
  EXPECT_THROW(image_token_count({1, 27, 28}), Error);
  EXPECT_THROW(image_token_count({0, 28, 28}), Error);
  try {
    build_vla_prompt(qwen3(), "dump <|image_pad|> here", k448, std::nullopt);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), "prompt: task text contains the control token <|image_pad|> at byte 5");
  }
}

TEST(VlaPrompt, TaskTextIsNfcNormalisedLikeAnyText) {
  VlaPrompt a = build_vla_prompt(qwen3(), "Cafe\u0301", std::nullopt, std::nullopt);
  VlaPrompt b = build_vla_prompt(qwen3(), "Caf\u00e9", std::nullopt, std::nullopt);
  EXPECT_EQ(a.ids, b.ids);
}

}  // namespace
}  // namespace sensvla::text
