// LoRA (Hu et al. 2021) on the decoder's projections, named and saved the
// way PEFT does, so an adapter trained here loads in PEFT and vice versa.
//
// A LoraLinear is a plain bias-free linear (the base weight, frozen, loaded
// from the checkpoint) that may carry an adapter: y = x W^T + s · B(A(drop(x)))
// with s = alpha / rank, A [r, D] Kaiming-uniform (PEFT's default: U(±1/√D)),
// B [O, r] zero, so a fresh adapter changes nothing. The adapter lives in its
// own dtype (float32 by default) even when the base is bf16, because the
// optimiser updates it. Merging folds s·B·A into W for inference; unmerging
// subtracts it again (exact in float32, rounded in bf16).
//
// Names: a projection at module path P (e.g.
// "model.language_model.layers.6.self_attn.q_proj") has parameters
// P.weight (base), P.lora_A.weight, P.lora_B.weight; in the adapter file
// they are "base_model.model." + P + ".lora_A.weight" / ".lora_B.weight".
//
// Legend: D in features, O out features, r rank, ... leading dims.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <string>
#include <vector>

namespace sensvla {
struct VlmConfig;
}

namespace sensvla::vlm {

struct LoraSpec {
  int64_t rank = 16;
  double alpha = 16.0;
  double dropout = 0.05;
  std::vector<int64_t> layers;       // decoder block indexes that get adapters
  std::vector<std::string> targets;  // projection names: q_proj, k_proj, v_proj, o_proj, gate_proj, up_proj, down_proj
  torch::Dtype dtype = torch::kFloat32;  // of A and B
};

// The paper's placement: the last `lora_layers` of the `n_layers` kept blocks.
LoraSpec lora_spec_from_config(const VlmConfig& config, int64_t n_layers);

struct LoraLinearImpl : torch::nn::Module {
  LoraLinearImpl(int64_t in, int64_t out, const torch::TensorOptions& options);
  // Registers lora_A / lora_B (on the base weight's device) and remembers s.
  void enable_lora(int64_t rank, double alpha, double dropout, torch::Dtype dtype);
  bool has_lora() const { return rank > 0; }
  // x [..., D] -> [..., O]
  torch::Tensor forward(const torch::Tensor& x);
  void merge();    // W += s·B·A; the adapter path is then skipped
  void unmerge();  // W -= s·B·A

  torch::Tensor weight;                               // [O, D] frozen base
  std::shared_ptr<torch::nn::Module> lora_A, lora_B;  // children holding "weight" (PEFT's layout)
  torch::Tensor a;                                    // [r, D] = lora_A.weight
  torch::Tensor b;                                    // [O, r] = lora_B.weight
  int64_t rank = 0;
  double scale = 0.0;
  double dropout = 0.0;
  bool merged = false;
};
TORCH_MODULE(LoraLinear);

// Enables adapters on every LoraLinear below `root` whose path is
// "...layers.{i}.{self_attn|mlp}.{target}" with i in spec.layers. Returns how
// many were adapted; BadInput when a listed layer or target matches nothing.
int64_t apply_lora(torch::nn::Module& root, const LoraSpec& spec);
void merge_lora(torch::nn::Module& root);
void unmerge_lora(torch::nn::Module& root);
// Adapter parameters (A and B of every enabled projection), by full path.
std::vector<std::pair<std::string, torch::Tensor>> lora_parameters(torch::nn::Module& root);

// DIR/adapter_model.safetensors (float32) + DIR/adapter_config.json, PEFT
// layout. `extra_modules` (child paths of root, e.g. "state_mlp") are saved
// whole, as PEFT does with modules_to_save.
void save_adapter(torch::nn::Module& root, const std::string& dir, const LoraSpec& spec,
                  const std::vector<std::string>& extra_modules = {});
// Reads an adapter saved by save_adapter (or PEFT's save_pretrained): applies
// LoRA from its adapter_config.json where the model has none yet, then copies
// every tensor. layers_to_transform may be a list, one index or null (every
// kept block); blocks beyond the kept ones (a truncated backbone) are left out
// and their tensors skipped. PEFT options this LoraLinear does not implement
// (use_rslora, use_dora, rank/alpha patterns, biases, a regex target_modules,
// ...) are refused, naming the key. Strict otherwise: a missing, mis-shaped or
// unknown tensor is a BadInput naming it.
LoraSpec load_adapter(torch::nn::Module& root, const std::string& dir,
                      const std::vector<std::string>& extra_modules = {});

}  // namespace sensvla::vlm
