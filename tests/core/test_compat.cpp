// The compat layer (core/torch_compat.h) on the LibTorch the build links:
// the plain attention against a naive per-element loop (causal, boolean and
// additive masks) and the fused kernel against the plain one; the autocast
// guard (CPU bf16: casts, nesting, restore); the warning redirect; the
// optimizer state key; and bf16 autocast through forward and backward.
#include <gtest/gtest.h>

#include <torch/version.h>

#include <cmath>
#include <string>
#include <vector>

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

// Masks, cross-attention shapes and a fully masked row through the path the
// layers call: on LibTorch 2.x the fused kernel for everything but a causal
// mask combined with an explicit one.
TEST(Compat, FusedPathAgreesWithPlainUnderMasks) {
  torch::manual_seed(2);
  auto q = torch::randn({2, 3, 5, 8}), k = torch::randn({2, 3, 7, 8}), v = torch::randn({2, 3, 7, 8});
  auto keep = torch::rand({2, 1, 5, 7}) > 0.3;
  keep.index_put_({0, 0, 1}, false);  // a query that sees nothing
  auto additive = torch::randn({2, 1, 5, 7});
  for (const auto& mask : std::vector<std::optional<torch::Tensor>>{std::nullopt, keep, additive}) {
    auto fast = compat::attention(q, k, v, mask, /*causal=*/false, 0.3);
    auto plain = compat::plain_attention(q, k, v, mask, /*causal=*/false, 0.3);
    ASSERT_EQ(fast.sizes(), plain.sizes());
    // A fully masked row: the plain path defines it as zero; SDPA's result is
    // NaN or garbage there, which no layer uses (padding queries).
    auto rows = mask.has_value() && mask->scalar_type() == torch::kBool ? mask->any(-1, true).expand({2, 3, 5, 1})
                                                                        : torch::ones({2, 3, 5, 1}, torch::kBool);
    auto diff = (fast - plain).abs().masked_fill(rows.logical_not(), 0.0);
    EXPECT_LT(torch::nan_to_num(diff, 1.0).max().item<float>(), 2e-5f) << "mask kind "
                                                                       << (mask ? mask->scalar_type() : torch::kFloat);
  }
  // Causal with a mask stays on the plain path and equals it exactly.
  auto qs = torch::randn({1, 2, 7, 8}), ks = torch::randn({1, 2, 7, 8}), vs = torch::randn({1, 2, 7, 8});
  auto square = torch::randn({1, 1, 7, 7});
  EXPECT_TRUE(torch::equal(compat::attention(qs, ks, vs, square, /*causal=*/true, 0.3),
                           compat::plain_attention(qs, ks, vs, square, /*causal=*/true, 0.3)));
}

TEST(Compat, BuildUsesTheFusedKernelOnLibTorch2) {
  // The fused path is what LibTorch 2.x builds (the default, the wheel's) run.
  EXPECT_EQ(compat::kHasFusedAttention, TORCH_VERSION_MAJOR >= 2) << "LibTorch " << TORCH_VERSION;
}

TEST(Compat, AutocastGuardCastsOnCpuNestsAndRestores) {
  auto a = torch::randn({4, 8}), b = torch::randn({8, 3});
  ASSERT_FALSE(compat::AutocastGuard::is_enabled(torch::kCPU));
  EXPECT_EQ(torch::matmul(a, b).scalar_type(), torch::kFloat32);
  {
    compat::AutocastGuard outer(torch::kCPU, true);
    EXPECT_TRUE(compat::AutocastGuard::is_enabled(torch::kCPU));
    auto y = torch::matmul(a, b);
    EXPECT_EQ(y.scalar_type(), torch::kBFloat16);
    EXPECT_LT((y.to(torch::kFloat32) - torch::matmul(a, b).to(torch::kFloat32)).abs().max().item<float>(), 1e-6f)
        << "two autocast matmuls of the same inputs agree";
    {
      compat::AutocastGuard off(torch::kCPU, false);  // disabled: changes nothing
      EXPECT_TRUE(compat::AutocastGuard::is_enabled(torch::kCPU));
      compat::AutocastGuard inner(torch::kCPU, true);
      EXPECT_EQ(torch::matmul(a, b).scalar_type(), torch::kBFloat16);
    }
    EXPECT_TRUE(compat::AutocastGuard::is_enabled(torch::kCPU)) << "inner guard restored the outer state";
  }
  EXPECT_FALSE(compat::AutocastGuard::is_enabled(torch::kCPU));
  EXPECT_EQ(torch::matmul(a, b).scalar_type(), torch::kFloat32);
}

// bf16 autocast on CPU through a forward and a backward: eligible ops run
// in bf16, parameters and their gradients stay float32 and close to the
// float32 run's.
TEST(Compat, Bf16AutocastTrainsOnCpu) {
  torch::manual_seed(3);
  torch::nn::Linear fc1(16, 32), fc2(32, 4);
  compat::LayerNorm norm(torch::nn::LayerNormOptions({32}));
  auto x = torch::randn({8, 16}), target = torch::randn({8, 4});
  auto run = [&](bool bf16) {
    for (auto* m : std::vector<torch::nn::Module*>{fc1.get(), fc2.get(), norm.get()}) m->zero_grad();
    compat::AutocastGuard guard(torch::kCPU, bf16);
    auto h = norm(fc1(x));
    EXPECT_EQ(h.scalar_type(), torch::kFloat32) << "the compat LayerNorm runs in its weight's dtype";
    auto y = fc2(torch::gelu(h));
    EXPECT_EQ(y.scalar_type(), bf16 ? torch::kBFloat16 : torch::kFloat32);
    auto loss = torch::mse_loss(y.to(torch::kFloat32), target);
    loss.backward();
    EXPECT_EQ(fc1->weight.grad().scalar_type(), torch::kFloat32);
    return std::make_pair(loss.item<float>(), fc1->weight.grad().clone());
  };
  auto [loss32, grad32] = run(false);
  auto [loss16, grad16] = run(true);
  EXPECT_NEAR(loss16, loss32, 0.02 * loss32);
  EXPECT_LT(((grad16 - grad32).norm() / grad32.norm()).item<float>(), 0.03f);
  EXPECT_GT((grad16 - grad32).abs().max().item<float>(), 0.0f) << "bf16 really ran (rounding shows)";
}

TEST(Compat, WarningRedirectCapturesAndRestores) {
  std::vector<std::string> seen;
  {
    compat::WarningRedirect redirect([&](const std::string& m) { seen.push_back(m); });
    TORCH_WARN("compat test warning ", 7);
  }
  ASSERT_EQ(seen.size(), 1u);
  EXPECT_NE(seen[0].find("compat test warning 7"), std::string::npos) << seen[0];
  TORCH_WARN("after the redirect");  // goes to the previous handler, not to `seen`
  EXPECT_EQ(seen.size(), 1u);
}

TEST(Compat, OptimizerStateKeyFindsTheParameterState) {
  auto p = torch::randn({3}, torch::requires_grad());
  auto other = torch::randn({2}, torch::requires_grad());
  torch::optim::AdamW opt({p, other}, torch::optim::AdamWOptions(1e-3));
  (p.sum() + other.sum()).backward();
  opt.step();
  auto& state = opt.state();
  ASSERT_EQ(state.count(compat::optimizer_state_key(state, p)), 1u);
  auto& adam = static_cast<torch::optim::AdamWParamState&>(*state.at(compat::optimizer_state_key(state, p)));
  EXPECT_EQ(adam.step(), 1);
  EXPECT_EQ(adam.exp_avg().sizes(), p.sizes());
  EXPECT_NE(compat::optimizer_state_key(state, p), compat::optimizer_state_key(state, other));
}

}  // namespace sensvla
