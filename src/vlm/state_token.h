// The state token (SPEC §4.1): the 20-d normalised vehicle state through a
// two-layer MLP to the decoder width, appended after the prompt as one input
// embedding. It is trainable and not part of the Hugging Face checkpoint, so
// unlike the backbone it is initialised here (torch.nn.Linear's default,
// U(±1/√fan_in) for weights and biases) and kept in float32; its output is
// cast to the decoder dtype.
//
// Legend: B batch, S = 20 state dims, Hs hidden, D decoder width.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include "vlm/layers.h"

namespace sensvla::vlm {

constexpr int64_t kStateDim = 20;  // SPEC §1 state vector

struct StateMlpImpl : torch::nn::Module {
  StateMlpImpl(int64_t state_dim, int64_t hidden, int64_t width, const torch::Device& device, uint64_t seed);
  // state [B, S] -> [B, D] float32 (fc2(silu(fc1(state))))
  torch::Tensor forward(const torch::Tensor& state);
  Linear fc1{nullptr};  // [Hs, S]
  Linear fc2{nullptr};  // [D, Hs]
};
TORCH_MODULE(StateMlp);

}  // namespace sensvla::vlm
