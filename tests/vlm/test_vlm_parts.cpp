// The pieces of the backbone against hand-computed values and direct,
// loop-based references written here: config parsing, MRoPE slot layout and
// angles, 3-D position ids, smart_resize and (un)patchify, the vision
// position interpolation and 2-D rotary, fused vs plain attention.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "test_util.h"
#include "core/torch_compat.h"
#include "vlm/decoder.h"
#include "vlm/image_preprocess.h"
#include "vlm/position_ids.h"
#include "vlm/random_checkpoint.h"
#include "vlm/vision.h"

namespace sensvla::vlm {
namespace {

using sensvla::testing::error_of;

TEST(VlmConfig, RoundTripsAndAcceptsBothRopeSpellings) {
  auto tiny = tiny_qwen3vl_config();
  auto c = parse_qwen3vl_config(qwen3vl_config_json(tiny), qwen3vl_preprocessor_json(tiny), "mem");
  EXPECT_EQ(c.text.head_dim, 32);
  EXPECT_EQ(c.text.mrope_section, (std::vector<int64_t>{6, 5, 5}));
  EXPECT_EQ(c.vision.deepstack_visual_indexes, (std::vector<int64_t>{1, 2, 3}));
  EXPECT_EQ(c.image.min_pixels, 64 * 64);

  // Newer spelling: rope_parameters with rope_theta inside; older preprocessor keys.
  auto j = nlohmann::json::parse(qwen3vl_config_json(tiny));
  auto& text = j["text_config"];
  text["rope_parameters"] = text["rope_scaling"];
  text["rope_parameters"]["rope_theta"] = 1234.0;
  text.erase("rope_scaling");
  text.erase("rope_theta");
  auto p = nlohmann::json::parse(qwen3vl_preprocessor_json(tiny));
  p.erase("size");
  p["min_pixels"] = 1024;
  p["max_pixels"] = 4096;
  auto c2 = parse_qwen3vl_config(j.dump(), p.dump(), "mem");
  EXPECT_EQ(c2.text.rope_theta, 1234.0);
  EXPECT_EQ(c2.text.mrope_section, (std::vector<int64_t>{6, 5, 5}));
  EXPECT_EQ(c2.image.max_pixels, 4096);
}

TEST(VlmConfig, ErrorsNameTheKey) {
  auto tiny = tiny_qwen3vl_config();
  auto j = nlohmann::json::parse(qwen3vl_config_json(tiny));
  j["text_config"].erase("head_dim");
  auto msg = error_of([&] { parse_qwen3vl_config(j.dump(), qwen3vl_preprocessor_json(tiny), "ckpt"); });
  EXPECT_NE(msg.find("ckpt/config.json: text_config.head_dim: required key is missing"), std::string::npos) << msg;
  j = nlohmann::json::parse(qwen3vl_config_json(tiny));
  j["text_config"]["rope_scaling"]["mrope_section"] = {6, 6, 6};
  msg = error_of([&] { parse_qwen3vl_config(j.dump(), qwen3vl_preprocessor_json(tiny), "ckpt"); });
  EXPECT_NE(msg.find("mrope_section"), std::string::npos) << msg;
}

// Where transformers 5.27 reads a key differently from the obvious reading.
TEST(VlmConfig, ReadsKeysAsTransformersDoes) {
  auto tiny = tiny_qwen3vl_config();
  auto j = nlohmann::json::parse(qwen3vl_config_json(tiny));
  auto p = nlohmann::json::parse(qwen3vl_preprocessor_json(tiny));
  // Tying is the top-level key, false when absent; text_config's copy is ignored.
  j.erase("tie_word_embeddings");
  j["text_config"]["tie_word_embeddings"] = true;
  EXPECT_FALSE(parse_qwen3vl_config(j.dump(), p.dump(), "mem").tie_word_embeddings);
  // min_pixels / max_pixels override "size" (Qwen2VLImageProcessor.__init__).
  p["min_pixels"] = 1024;
  auto c = parse_qwen3vl_config(j.dump(), p.dump(), "mem");
  EXPECT_EQ(c.image.min_pixels, 1024);
  EXPECT_EQ(c.image.max_pixels, 448 * 448);
  // The vision rotary base is vision_config.rope_parameters.rope_theta.
  EXPECT_EQ(c.vision.rope_theta, 10000.0);
  j["vision_config"]["rope_parameters"] = {{"rope_type", "axial"}, {"rope_theta", 500.0}};
  EXPECT_EQ(parse_qwen3vl_config(j.dump(), p.dump(), "mem").vision.rope_theta, 500.0);
  // Only the bicubic filter and the default steps are implemented.
  p["resample"] = 2;
  EXPECT_NE(error_of([&] { parse_qwen3vl_config(j.dump(), p.dump(), "mem"); }).find("resample"), std::string::npos);
  p["resample"] = 3;
  p["do_rescale"] = false;
  EXPECT_NE(error_of([&] { parse_qwen3vl_config(j.dump(), p.dump(), "mem"); }).find("do_rescale"),
            std::string::npos);
}

// transformers 5 saves the image processor inside processor_config.json and
// prefers it to preprocessor_config.json.
TEST(VlmConfig, NestedProcessorConfigWins) {
  sensvla::testing::TempDir dir;
  auto tiny = tiny_qwen3vl_config();
  sensvla::testing::write_bytes(dir.file("config.json"), qwen3vl_config_json(tiny));
  auto p = nlohmann::json::parse(qwen3vl_preprocessor_json(tiny));
  sensvla::testing::write_bytes(dir.file("preprocessor_config.json"), p.dump());
  EXPECT_EQ(load_qwen3vl_config(dir.path()).image.max_pixels, 448 * 448);
  p["size"]["longest_edge"] = 256 * 256;
  sensvla::testing::write_bytes(dir.file("processor_config.json"), nlohmann::json({{"image_processor", p}}).dump());
  EXPECT_EQ(load_qwen3vl_config(dir.path()).image.max_pixels, 256 * 256);
  std::filesystem::remove(dir.file("preprocessor_config.json"));
  EXPECT_EQ(load_qwen3vl_config(dir.path()).image.max_pixels, 256 * 256);
  p["size"].erase("longest_edge");
  sensvla::testing::write_bytes(dir.file("processor_config.json"), nlohmann::json({{"image_processor", p}}).dump());
  auto msg = error_of([&] { load_qwen3vl_config(dir.path()); });
  EXPECT_NE(msg.find("processor_config.json: image_processor: size.longest_edge"), std::string::npos) << msg;
}

TEST(Mrope, SlotLayoutInterleaved) {
  // 2B: 64 slots, sections 24/20/20: T H W T H W ... up to slot 59, then T.
  auto axes = mrope_slot_axes(64, {24, 20, 20});
  std::vector<int64_t> head = {0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2};
  std::vector<int64_t> tail = {1, 2, 0, 0, 0, 0};  // slots 58..63: 58%3=1 -> H, 59 -> W, 60..63 -> T
  for (int j = 0; j < 12; ++j) EXPECT_EQ(axes[j].item<int64_t>(), head[j]) << j;
  for (int j = 0; j < 6; ++j) EXPECT_EQ(axes[58 + j].item<int64_t>(), tail[j]) << 58 + j;
  EXPECT_EQ((axes == 0).sum().item<int64_t>(), 24);
  EXPECT_EQ((axes == 1).sum().item<int64_t>(), 20);
  EXPECT_EQ((axes == 2).sum().item<int64_t>(), 20);
  // Tiny: 16 slots, 6/5/5.
  auto tiny = mrope_slot_axes(16, {6, 5, 5});
  std::vector<int64_t> expected = {0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0};
  for (int j = 0; j < 16; ++j) EXPECT_EQ(tiny[j].item<int64_t>(), expected[j]) << j;
}

TEST(Mrope, AnglesMatchHandComputed) {
  // One token at (t, h, w) = (3, 5, 7), Dh = 32, theta = 5e6.
  auto pos = torch::tensor({3, 5, 7}, torch::kInt64).view({3, 1, 1});
  auto [cos, sin] = mrope_cos_sin(pos, rope_inv_freq(32, 5e6, torch::kCPU), mrope_slot_axes(16, {6, 5, 5}));
  ASSERT_EQ(cos.sizes(), torch::IntArrayRef({1, 1, 32}));
  const int64_t by_axis[3] = {3, 5, 7};
  const int axis[16] = {0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0};
  for (int d = 0; d < 32; ++d) {
    int j = d % 16;
    double angle = by_axis[axis[j]] * std::pow(5e6, -2.0 * j / 32.0);
    EXPECT_NEAR(cos[0][0][d].item<double>(), std::cos(angle), 1e-5) << d;
    EXPECT_NEAR(sin[0][0][d].item<double>(), std::sin(angle), 1e-5) << d;
  }
}

TEST(PositionIds, OneViewHandComputed) {
  // Grid (1, 4, 6) patches = 2 x 3 merged tokens.
  const int64_t vs = 151652, ve = 151653, pad = 151655;
  std::vector<int64_t> ids = {10, 11, vs, pad, pad, pad, pad, pad, pad, ve, 12, 13};
  auto r = rope_index(ids, {{1, 4, 6}}, 2, pad);
  std::vector<std::vector<int64_t>> expected = {
      {0, 1, 2, 3, 3, 3, 3, 3, 3, 6, 7, 8}, {0, 1, 2, 3, 3, 3, 4, 4, 4, 6, 7, 8}, {0, 1, 2, 3, 4, 5, 3, 4, 5, 6, 7, 8}};
  for (int a = 0; a < 3; ++a)
    for (size_t i = 0; i < ids.size(); ++i)
      EXPECT_EQ(r.position_ids[a][i].item<int64_t>(), expected[a][i]) << a << "," << i;
  EXPECT_EQ(r.next, 9);
}

TEST(PositionIds, TwoViewsHandComputed) {
  // View 1: grid (1, 4, 4) = 2 x 2 tokens; view 2: (1, 2, 6) = 1 x 3 tokens.
  const int64_t vs = 151652, ve = 151653, pad = 151655;
  std::vector<int64_t> ids = {vs, pad, pad, pad, pad, ve, vs, pad, pad, pad, ve, 20};
  auto r = rope_index(ids, {{1, 4, 4}, {1, 2, 6}}, 2, pad);
  std::vector<std::vector<int64_t>> expected = {
      {0, 1, 1, 1, 1, 3, 4, 5, 5, 5, 8, 9}, {0, 1, 1, 2, 2, 3, 4, 5, 5, 5, 8, 9}, {0, 1, 2, 1, 2, 3, 4, 5, 6, 7, 8, 9}};
  for (int a = 0; a < 3; ++a)
    for (size_t i = 0; i < ids.size(); ++i)
      EXPECT_EQ(r.position_ids[a][i].item<int64_t>(), expected[a][i]) << a << "," << i;
  EXPECT_EQ(r.next, 10);
  // The prompt builder lays out exactly this many image tokens.
  auto prompt = build_prompt_ids({20}, {{1, 4, 4}, {1, 2, 6}}, 2);
  EXPECT_EQ(std::count(prompt.begin(), prompt.end(), pad), 7);
  EXPECT_EQ(prompt.front(), 151644);
}

TEST(PositionIds, TextOnlyReducesTo1DRope) {
  std::vector<int64_t> ids = {5, 6, 7, 8, 9, 10, 11};
  auto r = rope_index(ids, {}, 2, 151655);
  for (int a = 0; a < 3; ++a) EXPECT_TRUE(r.position_ids[a].equal(torch::arange(7, torch::kInt64)));
  auto inv = rope_inv_freq(32, 5e6, torch::kCPU);
  auto [cos, sin] = mrope_cos_sin(r.position_ids.unsqueeze(1), inv, mrope_slot_axes(16, {6, 5, 5}));
  auto f = torch::arange(7, torch::kFloat32).unsqueeze(1) * inv.unsqueeze(0);  // plain 1-D RoPE
  auto emb = torch::cat({f, f}, -1);
  EXPECT_TRUE(torch::allclose(cos[0], emb.cos(), 1e-6, 1e-6));
  EXPECT_TRUE(torch::allclose(sin[0], emb.sin(), 1e-6, 1e-6));
}

TEST(PositionIds, MismatchedImageRunIsAnError) {
  const int64_t pad = 151655;
  EXPECT_NE(error_of([&] {
              rope_index({1, pad, pad, pad, 2}, {{1, 4, 4}}, 2, pad);
            }).find("<|image_pad|>"),
            std::string::npos);
  EXPECT_NE(error_of([&] { rope_index({1, 2}, {{1, 4, 4}}, 2, pad); }).find("1 image(s)"), std::string::npos);
}

using Size = std::pair<int64_t, int64_t>;

TEST(Preprocess, SmartResizeMatchesReference) {
  EXPECT_EQ(smart_resize(1000, 500, 32, 4096, 448 * 448), Size(608, 288));
  EXPECT_EQ(smart_resize(80, 112, 32, 4096, 448 * 448), Size(64, 128));  // ties to even
  EXPECT_EQ(smart_resize(50, 40, 32, 65536, 16777216), Size(288, 256));
  EXPECT_EQ(smart_resize(384, 384, 32, 65536, 448 * 448), Size(384, 384));
  EXPECT_EQ(smart_resize(448, 448, 32, 65536, 448 * 448), Size(448, 448));
  EXPECT_EQ(smart_resize(20, 100, 32, 1, 1 << 30), Size(32, 96));  // sides below 32 are fine (transformers)
  EXPECT_EQ(smart_resize(15, 2900, 32, 65536, 16777216), Size(32, 3584));  // 15 rounds to 0, then scaled up
  EXPECT_NE(error_of([] { smart_resize(32, 32 * 201, 32, 1, 1 << 30); }).find("aspect ratio"), std::string::npos);
}

TEST(Preprocess, PatchifyLayoutAndRoundTrip) {
  auto c = tiny_qwen3vl_config().image;
  auto image = torch::randn({3, 64, 96});
  auto pv = patchify(image, c);
  ASSERT_EQ(pv.sizes(), torch::IntArrayRef({24, 1536}));
  // Row 1 is the patch at (row 0, col 1) (merge-block order), laid out
  // (C, T, py, px) with the still frame repeated.
  auto patch = image.slice(1, 0, 16).slice(2, 16, 32);  // [3, 16, 16]
  auto expected = patch.unsqueeze(1).expand({3, 2, 16, 16}).reshape({-1});
  EXPECT_TRUE(pv[1].equal(expected));
  // Row 2 is (1, 0): the second row of the first 2x2 block; row 4 is (0, 2).
  EXPECT_TRUE(pv[2].view({3, 2, 16, 16})[0][0].equal(image[0].slice(0, 16, 32).slice(1, 0, 16)));
  EXPECT_TRUE(pv[4].view({3, 2, 16, 16})[1][1].equal(image[1].slice(0, 0, 16).slice(1, 32, 48)));
  EXPECT_TRUE(unpatchify(pv, {1, 4, 6}, c).equal(image));
}

TEST(Preprocess, NormalisesWithoutResizingAlignedImages) {
  auto c = tiny_qwen3vl_config().image;
  auto rgb = torch::randint(0, 256, {64, 96, 3}, torch::kInt64).to(torch::kUInt8);
  auto out = preprocess_image(rgb, c);
  EXPECT_EQ(out.grid, (Grid{1, 4, 6}));
  auto back = unpatchify(out.pixel_values, out.grid, c);  // [3, 64, 96]
  auto expected = rgb.permute({2, 0, 1}).to(torch::kFloat32) / 127.5 - 1.0;
  EXPECT_TRUE(torch::allclose(back, expected, 1e-6, 1e-6));
  // A 300 x 200 image resizes to smart_resize's size.
  auto resized = preprocess_image(torch::zeros({300, 200, 3}, torch::kUInt8), c);
  EXPECT_EQ(resized.grid, (Grid{1, 18, 12}));
  EXPECT_TRUE(torch::allclose(resized.pixel_values, torch::full_like(resized.pixel_values, -1.0)));
}

// Merge-block order written out as loops: block row, block col, then the
// 2 x 2 patches inside.
std::vector<std::pair<int64_t, int64_t>> merge_order(int64_t h, int64_t w) {
  std::vector<std::pair<int64_t, int64_t>> rc;
  for (int64_t br = 0; br < h / 2; ++br)
    for (int64_t bc = 0; bc < w / 2; ++bc)
      for (int64_t ir = 0; ir < 2; ++ir)
        for (int64_t ic = 0; ic < 2; ++ic) rc.emplace_back(br * 2 + ir, bc * 2 + ic);
  return rc;
}

TEST(Vision, PositionInterpolationMatchesLoops) {
  const int64_t side = 6, dim = 3;
  auto table = torch::randn({side * side, dim}, torch::kFloat64).to(torch::kFloat32);
  std::vector<Grid> grids = {{1, 4, 6}, {2, 2, 4}};
  auto got = interpolate_pos_embed(table, grids, 2);
  auto t = table.to(torch::kFloat64);
  int64_t row = 0;
  for (const auto& g : grids)
    for (int64_t frame = 0; frame < g[0]; ++frame)
      for (auto [r, c] : merge_order(g[1], g[2])) {
        double y = g[1] == 1 ? 0 : r * (side - 1.0) / (g[1] - 1), x = g[2] == 1 ? 0 : c * (side - 1.0) / (g[2] - 1);
        int64_t y0 = static_cast<int64_t>(std::floor(y)), x0 = static_cast<int64_t>(std::floor(x));
        int64_t y1 = std::min(y0 + 1, side - 1), x1 = std::min(x0 + 1, side - 1);
        double fy = y - y0, fx = x - x0;
        auto ref = t[y0 * side + x0] * ((1 - fy) * (1 - fx)) + t[y0 * side + x1] * ((1 - fy) * fx) +
                   t[y1 * side + x0] * (fy * (1 - fx)) + t[y1 * side + x1] * (fy * fx);
        EXPECT_TRUE(torch::allclose(got[row].to(torch::kFloat64), ref, 1e-5, 1e-5)) << "row " << row;
        ++row;
      }
  EXPECT_EQ(row, got.size(0));
}

// The fast path (the Conv3d weight as a linear map) against the reference's
// Conv3d: the same sums, so equal to rounding.
TEST(Vision, LinearPatchEmbeddingMatchesConv3d) {
  auto c = tiny_qwen3vl_config(3).vision;
  c.hidden_size = 256;  // wide enough for the two summation orders to differ
  c.num_heads = 4;
  VisionModel v(c, torch::TensorOptions().dtype(torch::kFloat32));
  torch::manual_seed(5);
  {
    torch::NoGradGuard no_grad;
    v->patch_proj->weight.normal_(0, 0.05);
    v->patch_proj->bias.normal_(0, 0.05);
  }
  auto x = torch::randn({40, c.patch_dim()});
  auto fast = v->embed_patches(x);
  v->exact_patch_embed = true;
  auto exact = v->embed_patches(x);
  EXPECT_TRUE(torch::allclose(fast, exact, 1e-5, 1e-5));
  v->to(torch::kBFloat16);
  auto xb = x.to(torch::kBFloat16), eb = v->embed_patches(xb);
  v->exact_patch_embed = false;
  auto fb = v->embed_patches(xb);
  // bf16: at most one rounding step (2^-8 relative) apart.
  auto step = eb.to(torch::kFloat32).abs() * std::ldexp(1.0, -7) + 1e-30;
  EXPECT_TRUE(((fb.to(torch::kFloat32) - eb.to(torch::kFloat32)).abs() <= step).all().item<bool>());
}

TEST(Vision, RotaryMatchesLoops) {
  const int64_t head_dim = 16, dim = 8;  // 4 row and 4 column frequencies
  std::vector<Grid> grids = {{1, 4, 6}, {1, 2, 2}};
  auto [cos, sin] = vision_rotary(grids, 2, head_dim, torch::kCPU);
  int64_t n = 0;
  for (const auto& g : grids)
    for (auto [r, c] : merge_order(g[1], g[2])) {
      for (int64_t k = 0; k < head_dim; ++k) {
        int64_t j = k % dim;  // cat(emb, emb)
        double freq = std::pow(10000.0, -2.0 * (j % (dim / 2)) / dim);
        double angle = (j < dim / 2 ? r : c) * freq;
        EXPECT_NEAR(cos[n][k].item<double>(), std::cos(angle), 1e-5) << n << "," << k;
        EXPECT_NEAR(sin[n][k].item<double>(), std::sin(angle), 1e-5) << n << "," << k;
      }
      ++n;
    }
  EXPECT_EQ(n, cos.size(0));
}

TEST(Attention, FusedMatchesPlain) {
  torch::manual_seed(3);
  auto q = torch::randn({2, 4, 9, 32}), k = torch::randn({2, 4, 9, 32}), v = torch::randn({2, 4, 9, 32});
  double scale = 1.0 / std::sqrt(32.0);
  EXPECT_TRUE(torch::allclose(compat::attention(q, k, v, std::nullopt, true, scale),
                              compat::plain_attention(q, k, v, std::nullopt, true, scale), 1e-5, 1e-5));
  EXPECT_TRUE(torch::allclose(compat::attention(q, k, v, std::nullopt, false, scale),
                              compat::plain_attention(q, k, v, std::nullopt, false, scale), 1e-5, 1e-5));
  auto valid = torch::ones({2, 9}, torch::kBool);
  valid[1].slice(0, 6).fill_(false);
  auto mask = causal_padding_mask(valid);
  auto fused = compat::attention(q, k, v, mask, false, scale);
  EXPECT_TRUE(torch::allclose(fused, compat::plain_attention(q, k, v, mask, false, scale), 1e-5, 1e-5));
  // The padding mask is causal for real tokens: row 1's first 6 outputs
  // equal an unpadded causal run over its first 6 tokens.
  auto short_run = compat::plain_attention(q[1].slice(1, 0, 6).unsqueeze(0), k[1].slice(1, 0, 6).unsqueeze(0),
                                           v[1].slice(1, 0, 6).unsqueeze(0), std::nullopt, true, scale);
  EXPECT_TRUE(torch::allclose(fused[1].slice(1, 0, 6), short_run[0], 1e-5, 1e-5));
  EXPECT_FALSE(torch::isnan(fused).any().item<bool>());
}

TEST(Attention, GqaQkNormMropeMatchesPerHeadReference) {
  torch::manual_seed(5);
  auto tc = tiny_qwen3vl_config().text;  // 4 query heads, 2 KV heads, Dh 32, D 64
  TextAttention attn(tc, torch::TensorOptions().dtype(torch::kFloat32));
  {
    torch::NoGradGuard no_grad;
    for (auto& p : attn->parameters()) p.normal_(0, 0.2);
  }
  const int64_t t = 6, dh = tc.head_dim, g = tc.num_attention_heads / tc.num_key_value_heads;
  auto x = torch::randn({1, t, tc.hidden_size});
  auto pos = torch::tensor({0, 1, 2, 2, 2, 5, 0, 1, 2, 3, 3, 5, 0, 1, 2, 3, 4, 5}, torch::kInt64).view({3, 1, t});
  auto [cos, sin] =
      mrope_cos_sin(pos, rope_inv_freq(dh, tc.rope_theta, torch::kCPU), mrope_slot_axes(dh / 2, tc.mrope_section));
  torch::NoGradGuard no_grad;
  auto got = attn->forward(x, cos, sin, torch::Tensor());

  // Reference: one query head at a time, its KV head h / g, explicit norm,
  // rotation and causal softmax.
  auto rms = [&](const torch::Tensor& v, const torch::Tensor& w) {
    return v / torch::sqrt(v.pow(2).mean(-1, true) + tc.rms_norm_eps) * w;
  };
  auto rope = [&](const torch::Tensor& v) { return v * cos[0] + rotate_half(v) * sin[0]; };
  auto wq = attn->q_proj->weight, wk = attn->k_proj->weight, wv = attn->v_proj->weight;
  std::vector<torch::Tensor> heads;
  for (int64_t h = 0; h < tc.num_attention_heads; ++h) {
    int64_t kv = h / g;
    auto q = rope(rms(torch::matmul(x[0], wq.slice(0, h * dh, (h + 1) * dh).t()), attn->q_norm->weight));
    auto k = rope(rms(torch::matmul(x[0], wk.slice(0, kv * dh, (kv + 1) * dh).t()), attn->k_norm->weight));
    auto v = torch::matmul(x[0], wv.slice(0, kv * dh, (kv + 1) * dh).t());
    auto out = torch::zeros({t, dh});
    for (int64_t i = 0; i < t; ++i) {
      auto scores = torch::matmul(k.slice(0, 0, i + 1), q[i]) / std::sqrt(static_cast<double>(dh));
      out[i] = torch::matmul(torch::softmax(scores, 0), v.slice(0, 0, i + 1));
    }
    heads.push_back(out);
  }
  auto expected = torch::matmul(torch::cat(heads, 1), attn->o_proj->weight.t());
  EXPECT_TRUE(torch::allclose(got[0], expected, 1e-4, 1e-5));
}

}  // namespace
}  // namespace sensvla::vlm
