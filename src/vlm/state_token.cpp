// State MLP: construction with a seeded, self-contained initialisation (so
// two models built with the same seed agree without touching the global RNG)
// and the forward.
#include "vlm/state_token.h"

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>

namespace sensvla::vlm {
namespace {

void init_uniform(Linear& l, uint64_t seed) {
  torch::NoGradGuard no_grad;
  auto gen = at::detail::createCPUGenerator(seed);
  double bound = 1.0 / std::sqrt(static_cast<double>(l->weight.size(1)));
  auto w = torch::empty(l->weight.sizes(), torch::kFloat32);
  w.uniform_(-bound, bound, gen);
  auto b = torch::empty(l->bias.sizes(), torch::kFloat32);
  b.uniform_(-bound, bound, gen);
  l->weight.copy_(w);
  l->bias.copy_(b);
  l->weight.set_requires_grad(true);
  l->bias.set_requires_grad(true);
}

}  // namespace

StateMlpImpl::StateMlpImpl(int64_t state_dim, int64_t hidden, int64_t width, const torch::Device& device,
                           uint64_t seed) {
  auto o = torch::TensorOptions().dtype(torch::kFloat32).device(device);
  fc1 = register_module("fc1", Linear(state_dim, hidden, true, o));
  fc2 = register_module("fc2", Linear(hidden, width, true, o));
  init_uniform(fc1, seed);
  init_uniform(fc2, seed + 1);
}

torch::Tensor StateMlpImpl::forward(const torch::Tensor& state) {
  TORCH_CHECK(state.dim() == 2 && state.size(1) == fc1->weight.size(1), "state: expected [B, ", fc1->weight.size(1),
              "], found ", state.sizes());
  return fc2(torch::silu(fc1(state.to(fc1->weight.device(), torch::kFloat32))));
}

}  // namespace sensvla::vlm
