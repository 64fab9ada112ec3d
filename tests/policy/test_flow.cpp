// Flow matching: targets and loss against their definitions, Beta(2, 5)
// moments, and the solvers' convergence orders on an analytic field.
#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>

#include <cmath>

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

}  // namespace
}  // namespace sensvla::policy
