// Qwen3-VL parity with Hugging Face transformers (the implementation the
// checkpoints were trained with) on a tiny random checkpoint that
// transformers itself creates and saves: our loader reads the directory
// transformers wrote, `sensvla vlm forward` runs it, and every tensor is
// compared with Qwen3VLForConditionalGeneration's (scripts/reference/
// qwen3vl_ref.py): input_ids, position_ids (get_rope_index), pixel_values,
// image_grid_thw exactly; hidden_states.{i}, image_embeds, deepstack.{k},
// logits within 1e-4 of the tensor's scale in float32 and 2e-2 in bfloat16
// (test_vlm_hf_parity.h says why). Preprocessing is compared with
// AutoProcessor's default (torchvision) image processor, its PIL backend and
// qwen-vl-utils' resize rule.
// The Qwen3-VL-2B-width checkpoint is test_vlm_hf_parity_2b.cpp (slow).
#include "test_vlm_hf_parity.h"

#include <filesystem>

#include "text/tokenizer.h"
#include "vlm/image_preprocess.h"
#include "vlm/position_ids.h"
#include "vlm/qwen3vl_config.h"

namespace sensvla::vlm::parity {
namespace {

using sensvla::testing::TempDir;

TEST(HfParity, TinyForwardOneAndTwoViews) {
  SKIP_WITHOUT_REFERENCE();
  TempDir tmp;
  std::string err;
  auto dir = make_checkpoint(tmp.file("ckpt"), "--preset tiny --seed 1", &err);
  ASSERT_FALSE(dir.empty()) << err;
  auto png = write_png(tmp.file("front.png"), 70, 100, 1);     // odd size, rounded to 64 x 96
  auto jpeg = write_jpeg(tmp.file("rear.jpg"), 200, 90, 2);   // portrait, another grid
  check_cases("tiny", dir,
              {{"one-f32", {png}},
               {"two-f32", {png, jpeg}},
               {"two-bf16", {png, jpeg}, "bfloat16"},
               {"two-f32-2-layers", {png, jpeg}, "float32", 2, false},
               {"one-f32-3-layers", {jpeg}, "float32", 3, false}},
              tmp);

  // Our prompt builder (used by the tests and the policy's layout) gives the
  // processor's ids too.
  auto tok = text::Tokenizer::load(dir + "/tokenizer.json");
  auto ids32 = tok->encode(kPrompt);
  auto ref = read_tensors(tmp.file("ref-two-f32.safetensors"));
  auto grid = ref["image_grid_thw"];
  std::vector<Grid> grids;
  for (int64_t i = 0; i < grid.size(0); ++i)
    grids.push_back({grid[i][0].item<int64_t>(), grid[i][1].item<int64_t>(), grid[i][2].item<int64_t>()});
  auto ids = build_prompt_ids(std::vector<int64_t>(ids32.begin(), ids32.end()), grids, 2);
  EXPECT_TRUE(torch::equal(torch::tensor(ids, torch::kInt64), ref["input_ids"]));
  auto pos = rope_index(ids, grids, 2, 151655).position_ids;
  EXPECT_TRUE(torch::equal(pos, ref["position_ids"]));
}

// An untied checkpoint (lm_head.weight stored) in the hub's file layout
// (preprocessor_config.json, no processor_config.json).
TEST(HfParity, TinyUntiedHubLayout) {
  SKIP_WITHOUT_REFERENCE();
  TempDir tmp;
  std::string err;
  auto dir = make_checkpoint(tmp.file("ckpt"), "--preset tiny --seed 2 --untied --processor-files separate", &err);
  ASSERT_FALSE(dir.empty()) << err;
  ASSERT_FALSE(std::filesystem::exists(dir + "/processor_config.json"));
  auto a = write_png(tmp.file("a.png"), 96, 64, 3);
  auto b = write_png(tmp.file("b.png"), 31, 45, 4);  // below the pixel minimum: scaled up
  check_cases("tiny-untied", dir, {{"two-f32", {a, b}}}, tmp);
}

TEST(HfParity, Preprocessing) {
  SKIP_WITHOUT_REFERENCE();
  TempDir tmp;
  std::string err;
  // The tiny preset's budget is 64² .. 512² pixels.
  auto dir = make_checkpoint(tmp.file("ckpt"), "--preset tiny --text-layers 3", &err);
  ASSERT_FALSE(dir.empty()) << err;
  struct Image {
    const char* what;
    int h, w;
    std::string kind;  // png, jpeg (ours), or a PNG layout PIL writes
  };
  const std::vector<Image> images = {
      {"tiny (sides round to 0)", 10, 12, "png"},
      {"odd", 333, 517, "png"},
      {"portrait", 900, 260, "png"},
      {"above the budget", 700, 800, "png"},
      {"below the minimum", 40, 50, "png"},
      {"odd, JPEG", 123, 321, "jpeg"},
      {"exact multiple, no resize", 256, 384, "png"},
      {"extreme aspect", 15, 2900, "png"},
      // Decoding: alpha dropped, not composited; grey and palettes expanded;
      // a gAMA chunk ignored; 16-bit samples cut to their high byte.
      {"RGBA PNG", 50, 70, "rgba"},
      {"grey PNG", 50, 70, "grey"},
      {"palette PNG", 50, 70, "palette"},
      {"gAMA 1.0 PNG", 50, 70, "gamma"},
      {"16-bit PNG", 50, 70, "rgb16"},
      // Photo files: turned upright by their EXIF orientation (all seven turns).
      {"EXIF 2 JPEG (mirror)", 24, 36, "exif2"},
      {"EXIF 3 JPEG (rotate 180)", 24, 36, "exif3"},
      {"EXIF 4 JPEG (flip)", 24, 36, "exif4"},
      {"EXIF 7 JPEG (transverse)", 24, 36, "exif7"},
      {"EXIF 8 JPEG (rotate ccw)", 24, 36, "exif8"},
      {"EXIF 6 JPEG (rotate cw)", 50, 70, "exif6"},
      {"EXIF 5 JPEG (transpose)", 40, 90, "exif5"},
  };
  nlohmann::json paths = nlohmann::json::array(), make = nlohmann::json::array();
  for (size_t i = 0; i < images.size(); ++i) {
    const auto& im = images[i];
    const bool jpeg = im.kind == "jpeg" || im.kind.rfind("exif", 0) == 0;
    auto path = tmp.file("img" + std::to_string(i) + (jpeg ? ".jpg" : ".png"));
    if (im.kind == "png")
      write_png(path, im.h, im.w, 10 + i);
    else if (im.kind == "jpeg")
      write_jpeg(path, im.h, im.w, 10 + i);
    else
      make.push_back({{"path", path}, {"kind", im.kind}, {"height", im.h}, {"width", im.w}, {"seed", 10 + i}});
    paths.push_back(path);
  }
  auto ref = reference("preprocess",
                       {{"dir", dir}, {"images", paths}, {"make", make}, {"out", tmp.file("pre.safetensors")}});
  auto t = read_tensors(tmp.file("pre.safetensors"));
  auto config = load_qwen3vl_config(dir);
  int agree_qvu = 0;
  for (size_t i = 0; i < images.size(); ++i) {
    std::string k = std::to_string(i), what = images[i].what;
    auto bytes = sensvla::testing::read_bytes(paths[i]);
    const auto* data = reinterpret_cast<const uint8_t*>(bytes.data());
    const bool jpeg = images[i].kind == "jpeg" || images[i].kind.rfind("exif", 0) == 0;
    auto decoded = jpeg ? io::decode_jpeg(data, bytes.size(), paths[i]) : io::decode_png(data, bytes.size(), paths[i]);
    if (jpeg) io::apply_exif_orientation(io::jpeg_exif_orientation(data, bytes.size()), &decoded);
    auto rgb = torch::from_blob(decoded.pixels.data(), {decoded.height, decoded.width, 3}, torch::kUInt8).clone();
    EXPECT_TRUE(torch::equal(rgb, t["decoded_pil." + k])) << what << ": decoded pixels differ from PIL's";
    // torchvision hands 16-bit PNGs over as uint16, which the processor then
    // normalises as if they were bytes: PIL's reading (and fast_pil) is the
    // one to match there.
    const bool wide = images[i].kind == "rgb16";
    const std::string fast = wide ? "fast_pil." : "fast.";
    if (!wide) {
      EXPECT_TRUE(torch::equal(rgb, t["decoded_tv." + k])) << what << ": decoded pixels differ from torchvision's";
      EXPECT_TRUE(torch::equal(t["fast." + k + ".pixel_values"], t["fast_pil." + k + ".pixel_values"]))
          << what << ": the processor gives other pixels for a PIL image than for a path";
    }

    auto pre = preprocess_image(rgb, config.image);
    auto grid = torch::tensor({pre.grid[0], pre.grid[1], pre.grid[2]}, torch::kInt64).view({1, 3});
    EXPECT_TRUE(torch::equal(grid, t[fast + k + ".grid"])) << what << ": grid " << grid;
    ASSERT_EQ(pre.pixel_values.sizes(), t[fast + k + ".pixel_values"].sizes()) << what;
    bool same = torch::equal(pre.pixel_values, t[fast + k + ".pixel_values"]);
    EXPECT_TRUE(same) << what << ": pixel_values differ from AutoProcessor's by up to "
                      << (pre.pixel_values - t[fast + k + ".pixel_values"]).abs().max().item<double>();
    // The PIL backend (backend="pil") resizes with PIL's bicubic: reported, not required.
    auto slow = t["pil." + k + ".pixel_values"];
    std::string slow_note = "other size";
    if (slow.sizes() == pre.pixel_values.sizes()) {
      char buf[64];
      // pixel_values = (x - 127.5) / 127.5, so 127.5 times a difference is in grey levels.
      std::snprintf(buf, sizeof buf, "up to %.3g grey levels off",
                    (slow - pre.pixel_values).abs().max().item<double>() * 127.5);
      slow_note = torch::equal(slow, pre.pixel_values) ? "identical" : buf;
    }
    const auto& entry = ref["images"][i];
    auto [h, w] = smart_resize(rgb.size(0), rgb.size(1), 32, config.image.min_pixels, config.image.max_pixels);
    EXPECT_EQ(entry["transformers"], nlohmann::json({h, w})) << what;
    bool qvu = entry.contains("qwen_vl_utils") && entry["qwen_vl_utils"] == nlohmann::json({h, w});
    agree_qvu += qvu;
    std::string qvu_note = qvu ? "agrees" : "differs: " + entry.value("qwen_vl_utils", nlohmann::json()).dump() + " (h, w)";
    std::printf("[preprocess] %-26s %4dx%-4d -> %4lldx%-4lld grid [1, %lld, %lld]; pixel_values %s; "
                "qwen-vl-utils %s; PIL backend %s\n",
                what.c_str(), static_cast<int>(rgb.size(1)), static_cast<int>(rgb.size(0)), static_cast<long long>(w),
                static_cast<long long>(h),
                static_cast<long long>(pre.grid[1]), static_cast<long long>(pre.grid[2]),
                same ? "identical" : "DIFFER", qvu_note.c_str(),
                slow_note.c_str());
    // Every size but the extreme aspect ratio agrees with qwen-vl-utils too
    // (it lifts the rounded 0-pixel side to 32 before the budget check).
    if (what != "extreme aspect") {
      EXPECT_TRUE(qvu) << what << ": qwen-vl-utils gives " << entry.dump();
    }
  }
  EXPECT_EQ(agree_qvu, static_cast<int>(images.size()) - 1);
  // `vlm forward` decodes files the same way (EXIF orientation included).
  const size_t exif = images.size() - 2;
  auto r = ours(dir, {paths[exif].get<std::string>()}, "x", tmp.file("exif.safetensors"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(torch::equal(read_tensors(tmp.file("exif.safetensors"))["pixel_values"],
                           t["fast." + std::to_string(exif) + ".pixel_values"]));
  std::fflush(stdout);
}

}  // namespace
}  // namespace sensvla::vlm::parity
