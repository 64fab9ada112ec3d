// Flow matching (SPEC §5). Convention, stated once and used everywhere:
// t = 1 is pure noise, t = 0 is data.
//
//   training:  eps ~ N(0, I), t ~ Beta(a, b), x_t = t·eps + (1 − t)·a,
//              target u = eps − a (= dx_t/dt), loss Σ_d w_d · mean((v − u)_d²)
//   inference: integrate dx/dt = v(x, t) from t = 1 (x = noise) down to t = 0
//              with N uniform steps of h = −1/N, Euler (N evaluations) or
//              midpoint (2N evaluations).
//
// Everything is in z-space (normalised actions). The samplers take any
// velocity function, so they are tested on analytic fields.
//
// Legend: B batch, A chunk length, D = 6 action dims.
#pragma once

#include <ATen/core/Generator.h>
#include <torch/types.h>

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace sensvla::policy {

// t ~ Beta(a, b), as X / (X + Y) with X ~ Gamma(a), Y ~ Gamma(b). [n] float32.
torch::Tensor sample_beta(int64_t n, double a, double b, std::optional<at::Generator> generator = std::nullopt);

struct FlowTargets {
  torch::Tensor t;    // [B]
  torch::Tensor x_t;  // [B, A, D] the noised chunk the expert sees
  torch::Tensor u;    // [B, A, D] target velocity eps − a
};
// actions [B, A, D] z-space; noise and t drawn from `generator`.
FlowTargets make_flow_targets(const torch::Tensor& actions, double beta_a, double beta_b,
                              std::optional<at::Generator> generator = std::nullopt);
// The same with given eps [B, A, D] and t [B] (for tests and fixed-noise evaluation).
FlowTargets flow_targets(const torch::Tensor& actions, const torch::Tensor& eps, const torch::Tensor& t);

// Σ_d w_d · mean over (B, A) of (v − u)_d²; scalar. weights: D entries.
torch::Tensor flow_loss(const torch::Tensor& v, const torch::Tensor& u, const std::vector<double>& weights);

enum class Solver { Euler, Midpoint };
Solver parse_solver(const std::string& name);  // "euler" | "midpoint"

// v(x [B, ...], t [B]) -> dx/dt with the shape of x.
using VelocityField = std::function<torch::Tensor(const torch::Tensor& x, const torch::Tensor& t)>;

// Integrates from t = 1 (x = noise) to t = 0 in `steps` uniform steps and
// returns x(0). Velocity evaluations: steps (Euler) or 2·steps (midpoint).
torch::Tensor integrate(const VelocityField& v, const torch::Tensor& noise, Solver solver, int64_t steps);
int64_t evaluations(Solver solver, int64_t steps);

}  // namespace sensvla::policy
