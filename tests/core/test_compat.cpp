// The compat attention against a naive per-element loop (causal, boolean
// and additive masks), and against the fused kernel where LibTorch has one.
#include <gtest/gtest.h>

#include <cmath>

#include "core/torch_compat.h"

namespace sensvla {
namespace {

// softmax attention for one (b, h) written out with scalar loops.
torch::Tensor naive(const torch::Tensor& q, const torch::Tensor& k, const torch::Tensor& v,
                    const torch::Tensor& allowed, double scale) {
  auto out = torch::zeros_like(q);
  auto qa = q.accessor<float, 4>(), ka = k.accessor<float, 4>(), va = v.accessor<float, 4>();
  auto ma = allowed.accessor<bool, 2>();
  auto oa = out.accessor<float, 4>();
  for (int64_t b = 0; b < q.size(0); ++b)
    for (int64_t h = 0; h < q.size(1); ++h)
      for (int64_t i = 0; i < q.size(2); ++i) {
        std::vector<double> w(k.size(2), 0.0);
        double top = -INFINITY, total = 0;
        for (int64_t j = 0; j < k.size(2); ++j) {
          if (!ma[i][j]) continue;
          double s = 0;
          for (int64_t d = 0; d < q.size(3); ++d) s += qa[b][h][i][d] * ka[b][h][j][d];
          w[j] = s * scale;
          top = std::max(top, w[j]);
        }
        for (int64_t j = 0; j < k.size(2); ++j) total += ma[i][j] ? std::exp(w[j] - top) : 0.0;
        for (int64_t j = 0; j < k.size(2); ++j) {
          double p = ma[i][j] ? std::exp(w[j] - top) / total : 0.0;
          for (int64_t d = 0; d < v.size(3); ++d) oa[b][h][i][d] += static_cast<float>(p * va[b][h][j][d]);
        }
      }
  return out;
}

}  // namespace

TEST(Compat, PlainAttentionMatchesNaiveLoops) {
  torch::manual_seed(0);
  auto q = torch::randn({2, 3, 5, 8}), k = torch::randn({2, 3, 7, 8}), v = torch::randn({2, 3, 7, 8});
  double scale = 1.0 / std::sqrt(8.0);
  auto all = torch::ones({5, 7}, torch::kBool);
  EXPECT_TRUE(torch::allclose(compat::plain_attention(q, k, v, std::nullopt, false, scale), naive(q, k, v, all, scale),
                              1e-5, 1e-5));
  auto causal = torch::ones({5, 7}, torch::kBool).tril(2);  // query block at the end of the keys
  EXPECT_TRUE(torch::allclose(compat::plain_attention(q, k, v, std::nullopt, true, scale),
                              naive(q, k, v, causal, scale), 1e-5, 1e-5));
  auto mask = torch::rand({5, 7}) > 0.3;
  mask.select(1, 0).fill_(true);
  EXPECT_TRUE(torch::allclose(compat::plain_attention(q, k, v, mask, false, scale), naive(q, k, v, mask, scale), 1e-5,
                              1e-5));
  auto additive = torch::zeros({5, 7}).masked_fill(mask.logical_not(), -1e9);
  EXPECT_TRUE(torch::allclose(compat::plain_attention(q, k, v, additive, false, scale), naive(q, k, v, mask, scale),
                              1e-5, 1e-5));
}

// A query whose keys are all masked (a padding row) attends nothing, and
// gradients through it stay finite (with -inf scores they were NaN, which
// reached LoRA weights once LoRA trained on batches of unequal prompts).
TEST(Compat, FullyMaskedRowIsZeroWithFiniteGradients) {
  torch::manual_seed(2);
  auto q = torch::randn({1, 2, 3, 8}, torch::requires_grad()), k = torch::randn({1, 2, 4, 8}, torch::requires_grad());
  auto v = torch::randn({1, 2, 4, 8}, torch::requires_grad());
  auto mask = torch::ones({1, 1, 3, 4}, torch::kBool);
  mask.index_put_({0, 0, 1}, false);  // query 1 sees no key
  auto out = compat::plain_attention(q, k, v, mask, false, 0.35);
  EXPECT_EQ(out.index({0, torch::indexing::Slice(), 1}).abs().max().item<float>(), 0.0f);
  out.sum().backward();
  for (const auto& t : {q, k, v}) EXPECT_TRUE(torch::isfinite(t.grad()).all().item<bool>());
  // The same with causal masking on top.
  q.mutable_grad() = torch::Tensor();
  compat::plain_attention(q, k, v, mask, true, 0.35).sum().backward();
  EXPECT_TRUE(torch::isfinite(q.grad()).all().item<bool>());
}

TEST(Compat, FusedAttentionAgreesWithPlain) {
  torch::manual_seed(1);
  auto q = torch::randn({1, 4, 6, 16}), k = torch::randn({1, 4, 6, 16}), v = torch::randn({1, 4, 6, 16});
  for (bool causal : {false, true}) {
    auto fused = compat::attention(q, k, v, std::nullopt, causal, 0.25);
    auto plain = compat::plain_attention(q, k, v, std::nullopt, causal, 0.25);
    EXPECT_TRUE(torch::allclose(fused, plain, 1e-5, 1e-5)) << "causal " << causal
                                                            << " fused kernel available: " << compat::kHasFusedAttention;
  }
}

}  // namespace sensvla
