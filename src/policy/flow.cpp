// Flow-matching targets, loss, the fixed-step ODE solvers and the guided
// (real-time chunking) velocity field.
#include "policy/flow.h"

#include <c10/core/InferenceMode.h>
#include <torch/autograd.h>

#include <cmath>

#include "core/error.h"

namespace sensvla::policy {

namespace {
// LibTorch 1.13 takes c10::optional, which std::optional does not convert to.
c10::optional<at::Generator> c10_generator(const std::optional<at::Generator>& g) {
  return g ? c10::optional<at::Generator>(*g) : c10::nullopt;
}
}  // namespace

torch::Tensor sample_beta(int64_t n, double a, double b, std::optional<at::Generator> generator) {
  TORCH_CHECK(a > 0 && b > 0, "Beta(", a, ", ", b, "): parameters must be positive");
  auto x = at::_standard_gamma(torch::full({n}, a, torch::kFloat64), c10_generator(generator));
  auto y = at::_standard_gamma(torch::full({n}, b, torch::kFloat64), c10_generator(generator));
  return (x / (x + y)).to(torch::kFloat32);
}

FlowTargets flow_targets(const torch::Tensor& actions, const torch::Tensor& eps, const torch::Tensor& t) {
  TORCH_CHECK(actions.dim() == 3 && eps.sizes() == actions.sizes(), "flow targets: actions ", actions.sizes(),
              " and noise ", eps.sizes(), " must both be [B, A, D]");
  TORCH_CHECK(t.dim() == 1 && t.size(0) == actions.size(0), "flow time: expected [", actions.size(0), "], found ",
              t.sizes());
  auto tt = t.to(actions.options()).view({-1, 1, 1});
  return {t.to(actions.options()), tt * eps + (1 - tt) * actions, eps - actions};
}

FlowTargets make_flow_targets(const torch::Tensor& actions, double beta_a, double beta_b,
                              std::optional<at::Generator> generator) {
  // Drawn on the CPU from the caller's generator so a seed gives the same
  // batch on every device.
  auto eps =
      at::normal(0.0, 1.0, actions.sizes(), c10_generator(generator), torch::TensorOptions().dtype(torch::kFloat32));
  auto t = sample_beta(actions.size(0), beta_a, beta_b, generator);
  return flow_targets(actions, eps.to(actions.options()), t.to(actions.device()));
}

torch::Tensor flow_loss(const torch::Tensor& v, const torch::Tensor& u, const std::vector<double>& weights) {
  TORCH_CHECK(v.sizes() == u.sizes() && v.dim() == 3, "flow loss: velocity ", v.sizes(), " and target ", u.sizes(),
              " must both be [B, A, D]");
  TORCH_CHECK(static_cast<int64_t>(weights.size()) == v.size(2), "flow loss: ", weights.size(), " weights for ",
              v.size(2), " components");
  auto w = torch::tensor(weights, torch::kFloat64).to(v.device(), torch::kFloat32);
  auto per_component = (v.to(torch::kFloat32) - u.to(torch::kFloat32)).pow(2).mean(torch::IntArrayRef{0, 1});  // [D]
  return (per_component * w).sum();
}

Solver parse_solver(const std::string& name) {
  if (name == "euler") return Solver::Euler;
  if (name == "midpoint") return Solver::Midpoint;
  throw_bad_input("flow.solver: '" + name + "': expected euler or midpoint");
}

int64_t evaluations(Solver solver, int64_t steps) { return solver == Solver::Euler ? steps : 2 * steps; }

torch::Tensor integrate(const VelocityField& v, const torch::Tensor& noise, Solver solver, int64_t steps) {
  TORCH_CHECK(steps > 0, "solver steps must be positive, got ", steps);
  const int64_t b = noise.size(0);
  const double h = -1.0 / static_cast<double>(steps);  // time runs from 1 down to 0
  auto x = noise;
  auto time = [&](double t) { return torch::full({b}, t, noise.options()); };
  for (int64_t i = 0; i < steps; ++i) {
    // t from the step index, not by accumulating h, so the last step lands on 0 exactly.
    const double t = 1.0 - static_cast<double>(i) / static_cast<double>(steps);
    if (solver == Solver::Euler) {
      x = x + h * v(x, time(t));
    } else {
      auto mid = x + (0.5 * h) * v(x, time(t));
      x = x + h * v(mid, time(t + 0.5 * h));
    }
  }
  return x;
}

torch::Tensor guidance_weights(int64_t steps, int64_t frozen, int64_t soft) {
  TORCH_CHECK(steps > 0 && frozen >= 0 && soft >= 0, "guidance weights: steps ", steps, ", frozen ", frozen, ", soft ",
              soft, ": expected steps > 0 and the others >= 0");
  std::vector<float> w(static_cast<size_t>(steps), 0.0f);
  for (int64_t i = 0; i < steps; ++i) {
    if (i < frozen) {
      w[static_cast<size_t>(i)] = 1.0f;
    } else if (i < frozen + soft) {
      const double c = static_cast<double>(frozen + soft - i) / static_cast<double>(soft + 1);
      w[static_cast<size_t>(i)] = static_cast<float>(c * std::expm1(c) / std::expm1(1.0));
    }
  }
  return torch::tensor(w, torch::kFloat32);
}

VelocityField guided_field(const VelocityField& v, const FlowGuidance& guidance) {
  TORCH_CHECK(guidance.target.dim() == 3 && guidance.weights.dim() == 1 &&
                  guidance.weights.size(0) == guidance.target.size(1),
              "guided solve: target ", guidance.target.sizes(), " must be [B, A, D] and weights ",
              guidance.weights.sizes(), " [A]");
  TORCH_CHECK(std::isfinite(guidance.beta) && guidance.beta > 0, "guided solve: beta ", guidance.beta,
              ", expected a finite value > 0");
  return [v, guidance](const torch::Tensor& x, const torch::Tensor& t) {
    TORCH_CHECK(!c10::InferenceMode::is_enabled(), "guided solve: needs autograd, called under InferenceMode");
    TORCH_CHECK(x.sizes() == guidance.target.sizes(), "guided solve: x ", x.sizes(), " and target ",
                guidance.target.sizes(), " differ");
    torch::AutoGradMode grad_on(true);
    auto xg = x.detach().requires_grad_(true);
    auto tt = t.to(x.options()).view({-1, 1, 1});  // [B, 1, 1]
    auto vel = v(xg, t);
    auto x0 = xg - tt * vel;  // the denoised estimate
    auto w = guidance.weights.to(x.options()).view({1, -1, 1});
    auto error = (w * (guidance.target.to(x.options()) - x0)).detach();
    auto vjp = torch::autograd::grad({x0}, {xg}, {error})[0];
    // (t² + (1 − t)²) / (t(1 − t)); t(1 − t) = 0 gives +inf, clipped to β.
    auto scale = ((tt * tt + (1 - tt) * (1 - tt)) / (tt * (1 - tt))).clamp_max(guidance.beta);
    return (vel - scale * vjp).detach();
  };
}

torch::Tensor integrate_guided(const VelocityField& v, const torch::Tensor& noise, Solver solver, int64_t steps,
                               const FlowGuidance& guidance) {
  return integrate(guided_field(v, guidance), noise, solver, steps);
}

}  // namespace sensvla::policy
