// The Qwen3-VL backbone as sensVLA uses it (SPEC §4.1): views + prompt ids
// + vehicle state -> C_vlm, the hidden states after the last kept decoder
// block (with the final RMSNorm applied), plus the masks and index ranges
// the policy needs to tell image, text and state tokens apart.
//
// Module tree = checkpoint key paths: "model.visual.*" (VisionModel),
// "model.language_model.*" (TextModel, first n_layers blocks), and our own
// "state_mlp.*" (not in the checkpoint). The backbone is frozen; LoRA
// (lora.h) and the state MLP are the trainable parts.
//
// Batching: sample b's sequence is its prompt ids followed by the state
// token; shorter samples are right-padded to the longest. Views of all
// samples are concatenated in sample order; sample b uses as many as its
// prompt has <|image_pad|> runs (zero is fine: absent cameras are simply
// left out of the prompt).
//
// Legend: B batch, T tokens (padded), D decoder width, N patches, P = 1536.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "vlm/decoder.h"
#include "vlm/qwen3vl_config.h"
#include "vlm/state_token.h"
#include "vlm/vision.h"
#include "vlm/weights.h"

namespace sensvla {
struct VlmConfig;
}

namespace sensvla::vlm {

struct Qwen3VLOptions {
  int64_t n_layers = 0;                  // decoder blocks kept; 0 = all
  torch::Dtype dtype = torch::kFloat32;  // backbone weights and activations
  torch::Device device = torch::kCPU;
  int64_t state_mlp_hidden = 512;  // 0 = no state MLP
  uint64_t seed = 0;               // state MLP initialisation
  // Load the output head for logits(): lm_head.weight when untied (151936 x D
  // more bytes), embed_tokens when tied. The policy never needs it.
  bool lm_head = false;
  // Accept n_layers below the number of DeepStack taps; the features of the
  // missing layers are dropped, as transformers does with num_hidden_layers
  // = n. The policy keeps every tap (vlm.n_layers >= 3).
  bool partial_deepstack = false;
  // Patch embedding as transformers' Conv3d (VisionModelImpl::exact_patch_embed):
  // bit-identical to it in bf16 on CPU, slower than the linear map.
  bool exact_patch_embed = false;
};
Qwen3VLOptions options_from_config(const VlmConfig& config);

struct BackboneInput {
  std::vector<std::vector<int64_t>> ids;  // per sample: prompt ids with <|image_pad|> runs
  torch::Tensor pixel_values;             // [N, P] every view of every sample, in order (or undefined)
  std::vector<Grid> grids;                // one per view
  torch::Tensor state;                    // [B, 20] normalised state, or undefined: no state token
  // The vision tower's output for every grid, in order, computed earlier
  // (a frozen-encoder cache); none: run the tower on pixel_values.
  std::optional<VisionOutput> vision;
};

using Range = std::pair<int64_t, int64_t>;  // [begin, end) token indexes

struct TokenLayout {
  std::vector<Range> images;  // one per view, in order
  std::vector<Range> text;    // maximal runs of prompt tokens between images
  int64_t state = -1;         // index of the state token, -1 without one
  int64_t length = 0;         // real tokens (the rest of the row is padding)
};

// What transformers returns beside the last hidden state, for parity checks
// (`sensvla vlm forward`) and probing.
struct ForwardTrace {
  // output_hidden_states: n_layers + 1 tensors [B, T, D], the input
  // embeddings, each block's output but the last before its DeepStack
  // addition, and the final norm's output (= BackboneOutput::hidden).
  std::vector<torch::Tensor> hidden_states;
  torch::Tensor image_embeds;            // [M, D] final merger, all views in order (undefined without views)
  std::vector<torch::Tensor> deepstack;  // per tap [M, D], the DeepStack mergers' outputs
};

struct BackboneOutput {
  torch::Tensor hidden;        // C_vlm [B, T, D], model dtype
  torch::Tensor mask;          // [B, T] bool: true = real token
  torch::Tensor image_mask;    // [B, T] bool
  torch::Tensor position_ids;  // [3, B, T] int64
  std::vector<TokenLayout> layout;
};

struct Qwen3VLImpl : torch::nn::Module {
  Qwen3VLImpl(const Qwen3VLConfig& config, const Qwen3VLOptions& options);
  // `trace`, when given, receives the intermediate tensors (ForwardTrace).
  BackboneOutput forward(const BackboneInput& input, ForwardTrace* trace = nullptr);
  // hidden [..., D] -> logits [..., V]; needs options.lm_head.
  torch::Tensor logits(const torch::Tensor& hidden);

  int64_t n_layers() const { return static_cast<int64_t>(language_model->layers->size()); }
  // Parameters that are not loaded from the checkpoint: adapters, state MLP.
  static bool owned_elsewhere(const std::string& name);

  Qwen3VLConfig config;
  Qwen3VLOptions options;
  std::shared_ptr<torch::nn::Module> model;  // "model": holds visual + language_model
  VisionModel visual{nullptr};
  TextModel language_model{nullptr};
  StateMlp state_mlp{nullptr};
  Linear lm_head{nullptr};  // [V, D], only for an untied checkpoint loaded with options.lm_head
};
TORCH_MODULE(Qwen3VL);

struct LoadedQwen3VL {
  Qwen3VL model{nullptr};
  LoadReport report;
};

// Reads DIR/config.json + preprocessor_config.json, builds the model with
// `options` and loads it strictly (weights.h). Unused checkpoint tensors
// are logged as a warning and listed in the report.
LoadedQwen3VL load_qwen3vl(const std::string& dir, const Qwen3VLOptions& options);

}  // namespace sensvla::vlm
