// Flow matching: targets and loss against their definitions, Beta(2, 5)
// moments, the solvers' convergence orders on an analytic field, and the
// guided (real-time chunking) solve on a Gaussian flow with a known solution.
#include <ATen/CPUGeneratorImpl.h>
#include <c10/core/InferenceMode.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "policy/flow.h"

namespace sensvla::policy {
namespace {

TEST(PolicyFlow, BetaSamplesHaveTheRightMoments) {
  auto gen = at::detail::createCPUGenerator(42);
  auto t = sample_beta(200000, 2.0, 5.0, gen).to(torch::kFloat64);
  // Beta(2, 5): mean 2/7, variance ab / ((a+b)^2 (a+b+1)) = 10/392.
  EXPECT_NEAR(t.mean().item<double>(), 2.0 / 7.0, 2e-3);
  EXPECT_NEAR(t.var().item<double>(), 10.0 / 392.0, 5e-4);
  EXPECT_GT(t.min().item<double>(), 0.0);
  EXPECT_LT(t.max().item<double>(), 1.0);
  // Same seed, same draw.
  EXPECT_TRUE(torch::equal(sample_beta(5, 2, 5, at::detail::createCPUGenerator(7)),
                           sample_beta(5, 2, 5, at::detail::createCPUGenerator(7))));
}

TEST(PolicyFlow, TargetsFollowTheConvention) {
  auto a = torch::randn({3, 10, 6}), eps = torch::randn({3, 10, 6});
  auto f = flow_targets(a, eps, torch::tensor({1.0f, 0.0f, 0.25f}));
  EXPECT_TRUE(torch::allclose(f.x_t[0], eps[0]));  // t = 1 is noise
  EXPECT_TRUE(torch::allclose(f.x_t[1], a[1]));    // t = 0 is data
  EXPECT_TRUE(torch::allclose(f.x_t[2], 0.25 * eps[2] + 0.75 * a[2]));
  // u is dx_t/dt: a finite difference in t reproduces it.
  auto g = flow_targets(a, eps, torch::tensor({1.0f, 0.0f, 0.26f}));
  EXPECT_TRUE(torch::allclose((g.x_t[2] - f.x_t[2]) / 0.01, f.u[2], 1e-3, 1e-3));
  EXPECT_THROW(flow_targets(a, eps, torch::rand({2})), c10::Error);
}

TEST(PolicyFlow, LossIsTheWeightedSumOfComponentMeans) {
  auto v = torch::randn({4, 10, 6}), u = torch::randn({4, 10, 6});
  std::vector<double> w = {1, 0.5, 2, 0, 1, 3};
  double ref = 0;
  for (int d = 0; d < 6; ++d) {
    double s = 0;
    for (int b = 0; b < 4; ++b)
      for (int k = 0; k < 10; ++k) s += std::pow(v[b][k][d].item<double>() - u[b][k][d].item<double>(), 2);
    ref += w[d] * s / 40.0;
  }
  EXPECT_NEAR(flow_loss(v, u, w).item<double>(), ref, 1e-4 * ref);
  EXPECT_THROW(flow_loss(v, u, {1, 1}), c10::Error);
}

// dx/dt = (2t + cos t)·x has x(0) = x(1)·exp(−(1 + sin 1)).
double solver_error(Solver solver, int64_t steps) {
  auto x1 = torch::tensor({1.0, -0.5, 2.0}, torch::kFloat64).view({3, 1});
  auto field = [](const torch::Tensor& x, const torch::Tensor& t) { return (2 * t + torch::cos(t)).view({-1, 1}) * x; };
  auto x0 = integrate(field, x1, solver, steps);
  auto exact = x1 * std::exp(-(1.0 + std::sin(1.0)));
  return (x0 - exact).abs().max().item<double>();
}

TEST(PolicyFlow, EulerIsFirstOrderMidpointSecondOrder) {
  // Observed order log2(e(N) / e(2N)); at N = 10 the midpoint's is still
  // 2.13 (higher-order terms), from N = 20 on it is within 0.07 of 2.
  for (int64_t n : {20, 40, 80}) {
    double euler = std::log2(solver_error(Solver::Euler, n) / solver_error(Solver::Euler, 2 * n));
    double mid = std::log2(solver_error(Solver::Midpoint, n) / solver_error(Solver::Midpoint, 2 * n));
    EXPECT_NEAR(euler, 1.0, 0.07) << "N = " << n;
    EXPECT_NEAR(mid, 2.0, 0.07) << "N = " << n;
  }
  EXPECT_LT(solver_error(Solver::Midpoint, 10), solver_error(Solver::Euler, 10));
}

TEST(PolicyFlow, SolverCountsEvaluationsAndEndsAtZero) {
  std::vector<double> times;
  auto field = [&](const torch::Tensor& x, const torch::Tensor& t) {
    times.push_back(t[0].item<double>());
    return torch::zeros_like(x);
  };
  integrate(field, torch::zeros({1, 1}, torch::kFloat64), Solver::Midpoint, 4);
  EXPECT_EQ(static_cast<int64_t>(times.size()), evaluations(Solver::Midpoint, 4));
  EXPECT_EQ(times, (std::vector<double>{1.0, 0.875, 0.75, 0.625, 0.5, 0.375, 0.25, 0.125}));
  EXPECT_EQ(parse_solver("euler"), Solver::Euler);
  EXPECT_THROW(parse_solver("rk4"), std::exception);
}


// Guided solve (real-time chunking) on Gaussian data a ~ N(μ, σ²) per
// component: E[a | x_t] = μ + (1 − t)σ²/(t² + (1 − t)²σ²)·(x_t − (1 − t)μ),
// the velocity is (x_t − E[a | x_t]) / t and the flow maps x(1) = ε to
// x(0) = μ + σ·ε exactly. The denoised estimate depends on x_t (unlike a
// field toward one fixed point, whose Jacobian is zero), so guidance acts.
struct GaussianFlow {
  torch::Tensor mu, sigma;  // [1, A, D]
  torch::Tensor operator()(const torch::Tensor& x, const torch::Tensor& t) const {
    auto tt = t.view({-1, 1, 1});
    auto s2 = sigma * sigma;
    auto mean = mu + (1 - tt) * s2 / (tt * tt + (1 - tt) * (1 - tt) * s2) * (x - (1 - tt) * mu);
    return (x - mean) / tt;
  }
};

TEST(PolicyFlow, GuidanceWeightsFollowThePaperSchedule) {
  auto w = guidance_weights(10, 3, 2);
  auto decay = [](double c) { return c * std::expm1(c) / std::expm1(1.0); };
  std::vector<double> expected = {1, 1, 1, decay(2.0 / 3), decay(1.0 / 3), 0, 0, 0, 0, 0};
  for (int64_t i = 0; i < 10; ++i) EXPECT_NEAR(w[i].item<double>(), expected[static_cast<size_t>(i)], 1e-6) << i;
  EXPECT_NEAR(decay(2.0 / 3), 0.3677, 1e-4);  // the values policy.h quotes
  EXPECT_NEAR(decay(1.0 / 3), 0.0767, 1e-4);
  EXPECT_NEAR(guidance_weights(4, 3, 5).sum().item<double>(), 3.0 + decay(5.0 / 6), 1e-6);  // clipped to the chunk
  EXPECT_EQ(guidance_weights(4, 0, 0).sum().item<double>(), 0.0);
}

TEST(PolicyFlow, GuidedSolvePinsTheFrozenStepsOfAnAnalyticFlow) {
  const int64_t a = 10, d = 6, frozen = 3, soft = 2;
  auto gen = at::detail::createCPUGenerator(3);
  auto opts = torch::TensorOptions().dtype(torch::kFloat64);
  GaussianFlow field{at::normal(0.0, 1.0, {1, a, d}, gen, opts), 0.5 + at::rand({1, a, d}, gen, opts)};
  auto noise = at::normal(0.0, 1.0, {2, a, d}, gen, opts);
  auto exact = field.mu + field.sigma * noise;
  auto plain = integrate(field, noise, Solver::Midpoint, 10);
  EXPECT_LT((plain - exact).abs().max().item<double>(), 5e-3);  // the field is what it claims

  // The target: 3σ away from where the flow lands, on every step.
  auto target = exact + 3 * field.sigma;
  auto weights = guidance_weights(a, frozen, soft).to(torch::kFloat64);
  auto miss = [&](const torch::Tensor& x, int64_t from, int64_t n) {
    return ((x - target) / field.sigma).narrow(1, from, n).abs().max().item<double>();  // in σ
  };
  auto solve = [&](double beta, Solver solver) {
    return integrate_guided(field, noise, solver, 10, FlowGuidance{target, weights, beta});
  };
  auto guided = solve(5.0, Solver::Midpoint);
  std::printf("frozen miss (sigma): unguided %.4f, beta 5 %.4f, beta 20 %.4f, euler beta 5 %.4f; soft step %.4f\n",
              miss(plain, 0, frozen), miss(guided, 0, frozen), miss(solve(20.0, Solver::Midpoint), 0, frozen),
              miss(solve(5.0, Solver::Euler), 0, frozen), miss(guided, frozen, 1));
  // Measured (this seed): the unguided solve misses the frozen steps by
  // 3σ; β = 5 leaves 0.46σ (midpoint; 0.41σ Euler): guidance is a
  // posterior pull against the prior, not a clamp, and a 3σ target lies
  // far out in the prior; β = 20 leaves 0.017σ. The first soft step
  // (W = 0.37) lands at 1.26σ; a step with W = 0 is untouched
  // (components are independent in this field, so its VJP is 0).
  EXPECT_NEAR(miss(plain, 0, frozen), 3.0, 1e-2);
  EXPECT_LT(miss(guided, 0, frozen), 0.55);
  EXPECT_LT(miss(solve(20.0, Solver::Midpoint), 0, frozen), 0.05);
  EXPECT_LT(miss(solve(5.0, Solver::Euler), 0, frozen), 0.5);
  EXPECT_LT(miss(guided, frozen, 1), 1.5);
  EXPECT_TRUE(torch::allclose(guided.narrow(1, frozen + soft, a - frozen - soft),
                              plain.narrow(1, frozen + soft, a - frozen - soft), 0, 1e-12));
}

TEST(PolicyFlow, GuidedSolveNeedsAutogradAndConsistentShapes) {
  GaussianFlow field{torch::zeros({1, 4, 2}), torch::ones({1, 4, 2})};
  FlowGuidance g{torch::zeros({1, 4, 2}), guidance_weights(4, 2, 1), 5.0};
  {
    c10::InferenceMode inference;
    EXPECT_THROW(integrate_guided(field, torch::randn({1, 4, 2}), Solver::Euler, 4, g), c10::Error);
  }
  EXPECT_THROW(integrate_guided(field, torch::randn({1, 5, 2}), Solver::Euler, 4, g), c10::Error);
  g.beta = 0;
  EXPECT_THROW(guided_field(field, g), c10::Error);
}

}  // namespace
}  // namespace sensvla::policy
