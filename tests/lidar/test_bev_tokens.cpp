// BEV tokenizer: shapes for both configs, the resampler's cross-attention
// against an explicit per-head softmax, token dropout, position awareness,
// gradients to every trainable tensor.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include "core/config.h"
#include "lidar/bev_tokens.h"
#include "lidar/encoder.h"
#include "test_util.h"

namespace sensvla::lidar {
namespace {

BevShape small_shape() { return BevShape{12, 4, 6, 2}; }

BevConfig bev_config(int tokens, int depth) {
  BevConfig b;
  b.tokens = tokens;
  b.resampler_depth = depth;
  return b;
}

// One resampler layer written out: per head, softmax(q k^T / sqrt(d)) v.
torch::Tensor naive_layer(ResamplerLayerImpl& l, const torch::Tensor& latents, const torch::Tensor& inputs) {
  auto query = l.norm_latents(latents);
  auto source = torch::cat({l.norm_inputs(inputs), query}, 1);
  auto q = l.q(query), k = l.k(source), v = l.v(source);
  const int64_t d = latents.size(2), dh = d / l.heads;
  auto attended = torch::zeros_like(q);
  for (int64_t b = 0; b < latents.size(0); ++b) {
    for (int64_t h = 0; h < l.heads; ++h) {
      auto qs = q[b].slice(1, h * dh, (h + 1) * dh), ks = k[b].slice(1, h * dh, (h + 1) * dh);
      auto vs = v[b].slice(1, h * dh, (h + 1) * dh);
      auto weights = torch::softmax(torch::matmul(qs, ks.t()) / std::sqrt(static_cast<double>(dh)), 1);
      attended[b].slice(1, h * dh, (h + 1) * dh) = torch::matmul(weights, vs);
    }
  }
  auto x = latents + l.o(attended);
  return x + l.fc2(torch::gelu(l.fc1(l.norm_mlp(x))));
}

TEST(BevTokens, ResamplerLayerMatchesPerHeadSoftmax) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(0);
  ResamplerLayer layer(16, 4);
  auto latents = torch::randn({2, 5, 16}), inputs = torch::randn({2, 30, 16});
  EXPECT_TRUE(torch::allclose(layer->forward(latents, inputs), naive_layer(*layer, latents, inputs), 1e-5, 1e-5));
}

TEST(BevTokens, ShapesForBothConfigs) {
  torch::NoGradGuard no_grad;
  for (const char* name : {"configs/tiny.toml", "configs/sensvla-2b.toml"}) {
    auto config = load_config(sensvla::testing::source_path(name));
    BevTokenizer tokenizer(config);
    auto shape = bev_shape(config.lidar);
    EXPECT_EQ(tokenizer->row_embed.sizes(), (std::vector<int64_t>{shape.height, config.expert.width}));
    EXPECT_EQ(tokenizer->col_embed.sizes(), (std::vector<int64_t>{shape.width, config.expert.width}));
    if (std::string(name) == "configs/tiny.toml") {
      auto tokens = tokenizer->forward(torch::randn({2, shape.channels, shape.height, shape.width}));
      EXPECT_EQ(tokens.sizes(), (std::vector<int64_t>{2, config.bev.tokens, config.expert.width}));
    }
  }
}

TEST(BevTokens, KeepMaskZeroesDroppedTokensOnly) {
  torch::NoGradGuard no_grad;
  BevTokenizer tokenizer(small_shape(), bev_config(6, 2), 16, 4);
  auto bev = torch::randn({3, 12, 4, 6});
  auto all = tokenizer->forward(bev);
  auto gen = at::detail::createCPUGenerator(42);
  auto keep = draw_token_keep(3, 6, 0.5, gen);
  auto masked = tokenizer->forward(bev, keep);
  auto k = keep.unsqueeze(2).expand_as(all);
  EXPECT_TRUE(torch::equal(masked.masked_select(k), all.masked_select(k)));
  EXPECT_EQ(masked.masked_select(k.logical_not()).abs().sum().item<float>(), 0.0f);
  EXPECT_THROW(tokenizer->forward(bev, torch::ones({3, 5}, torch::kBool)), c10::Error);
  EXPECT_THROW(tokenizer->forward(torch::randn({3, 12, 4, 5})), c10::Error);
}

TEST(BevTokens, TokenDropoutRateAndAtLeastOneKept) {
  auto gen = at::detail::createCPUGenerator(7);
  auto keep = draw_token_keep(2000, 32, 0.25, gen);
  EXPECT_NEAR(keep.to(torch::kFloat32).mean().item<float>(), 0.75, 0.01);
  auto heavy = draw_token_keep(500, 4, 0.95, gen);
  EXPECT_TRUE(heavy.any(1).all().item<bool>());
  auto g1 = at::detail::createCPUGenerator(3), g2 = at::detail::createCPUGenerator(3);
  EXPECT_TRUE(torch::equal(draw_token_keep(4, 8, 0.3, g1), draw_token_keep(4, 8, 0.3, g2)));
  EXPECT_NE(sensvla::testing::error_of([&] { draw_token_keep(1, 1, 1.0, gen); }).find("bev.token_dropout"),
            std::string::npos);
}

TEST(BevTokens, TokensDependOnWhereFeaturesAre) {
  torch::NoGradGuard no_grad;
  BevTokenizer tokenizer(small_shape(), bev_config(4, 1), 16, 4);
  auto bev = torch::zeros({1, 12, 4, 6});
  bev[0].select(1, 1).select(1, 2).fill_(3.0);
  auto moved = torch::zeros({1, 12, 4, 6});
  moved[0].select(1, 2).select(1, 4).fill_(3.0);
  // Same content at another cell: only the positional embedding tells them apart.
  EXPECT_GT((tokenizer->forward(bev) - tokenizer->forward(moved)).abs().max().item<float>(), 1e-4);
}

TEST(BevTokens, GradientsReachEveryParameter) {
  BevTokenizer tokenizer(small_shape(), bev_config(4, 2), 16, 4);
  tokenizer->forward(torch::randn({2, 12, 4, 6})).pow(2).sum().backward();
  for (const auto& item : tokenizer->named_parameters(true)) {
    ASSERT_TRUE(item.value().grad().defined()) << item.key();
    EXPECT_GT(item.value().grad().abs().sum().item<float>(), 0.0f) << item.key();
  }
}

}  // namespace
}  // namespace sensvla::lidar
