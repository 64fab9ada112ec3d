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
// Guided solve (real-time chunking, Black, Galliker & Levine 2025, after
// ΠGDM): the new chunk's first steps are inpainted toward a target Y that
// the previous chunk executes meanwhile. At every velocity evaluation
//
//   x̂₀ = x_t − t·v(x_t, t)                     the denoised estimate
//   g   = (∂x̂₀/∂x_t)ᵀ · (W ⊙ (Y − x̂₀))         one vector-Jacobian product
//   v_g = v − min(β, (t² + (1 − t)²) / (t·(1 − t))) · g
//
// W [A] weighs chunk steps: 1 on the d frozen steps, c·(e^c − 1)/(e − 1)
// with c = (d + s − i)/(s + 1) over the s soft steps i = d .. d + s − 1
// (the paper's H − s − i over H − s − d + 1 with its overlap H − s = d + s),
// 0 after. Translation from the paper's time τ (0 = noise, 1 = data) to ours:
// t = 1 − τ, so its velocity dA/dτ is −v and its estimate A + (1 − τ)·v_τ is
// our x̂₀ = x − t·v; its guidance is added to dA/dτ, hence subtracted from
// v; its weight (1 − τ)/(τ·r²), r² = (1 − τ)²/(τ² + (1 − τ)²), reads
// (τ² + (1 − τ)²)/(τ(1 − τ)), symmetric in τ ↔ 1 − τ: the same formula in t.
// It is clipped at β (∞ at both ends, 2 at t = ½). Steps with W = 0 still
// feel the guidance through the expert's attention across the chunk.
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

// RTC's per-step weights W [steps] float32: 1 for i < frozen, the
// exponential decay above over the next `soft` steps, 0 after (all clipped
// to the chunk).
torch::Tensor guidance_weights(int64_t steps, int64_t frozen, int64_t soft);

struct FlowGuidance {
  torch::Tensor target;   // Y [B, A, D] z-space; read where weights > 0
  torch::Tensor weights;  // W [A]
  double beta = 5.0;      // the clip on the guidance weight
};

// v_g above as a velocity field: each evaluation runs `v` with autograd on
// (one forward and one backward through it), so it needs grad mode
// available: not under c10::InferenceMode. Returns detached tensors.
VelocityField guided_field(const VelocityField& v, const FlowGuidance& guidance);
// integrate() over guided_field: the same steps and time grid.
torch::Tensor integrate_guided(const VelocityField& v, const torch::Tensor& noise, Solver solver, int64_t steps,
                               const FlowGuidance& guidance);

}  // namespace sensvla::policy
