// Qwen3-VL parity with Hugging Face transformers at the exact Qwen3-VL-2B
// widths and heads (text 2048 wide, 16 query / 8 KV heads of 128, MLP 6144,
// MRoPE 24/20/20; vision 1024 wide, 16 heads, MLP 4096, three DeepStack
// mergers into a 2048-wide decoder; the real 151936-row vocabulary and image
// processor) with 3 decoder layers and 3 vision blocks (tapped after blocks
// 0, 1, 2: the real taps 5, 11, 17 need 18 blocks). transformers creates and
// saves the checkpoint (2.4 GB in float32); one and two views, float32 and
// bfloat16, every tensor as in test_vlm_hf_parity.cpp, and the policy's linear
// patch embedding beside the reference's Conv3d. Slow: about 2 min on 2 cores,
// 4.4 GB of memory at peak (transformers creating the checkpoint).
#include "test_vlm_hf_parity.h"

namespace sensvla::vlm::parity {
namespace {

TEST(HfParity, TwoBWidthsOneAndTwoViews) {
  SKIP_WITHOUT_REFERENCE();
  sensvla::testing::TempDir tmp;
  std::string err;
  auto dir = make_checkpoint(tmp.file("ckpt"), "--preset 2b --seed 5", &err);
  ASSERT_FALSE(dir.empty()) << err;
  // 300 x 400 -> 288 x 384 (grid 18 x 24); 256 x 200 is below 65536 pixels and
  // scales up to 320 x 256 (grid 20 x 16).
  auto png = write_png(tmp.file("front.png"), 300, 400, 21);
  auto jpeg = write_jpeg(tmp.file("rear.jpg"), 256, 200, 22);
  check_cases("2b", dir,
              {{"one-f32", {png}},
               {"two-f32", {png, jpeg}},
               {"two-bf16", {png, jpeg}, "bfloat16"},
               // The policy's path: the linear patch embedding (see kBf16Tolerance).
               {"two-bf16-linear", {png, jpeg}, "bfloat16", 0, true, "--patch-embed linear", "two-bf16"},
               {"two-f32-linear", {png, jpeg}, "float32", 0, true, "--patch-embed linear", "two-f32"}},
              tmp);
}

}  // namespace
}  // namespace sensvla::vlm::parity
