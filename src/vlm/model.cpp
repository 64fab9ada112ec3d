// Backbone forward: vision tower over all views, token embedding with the
// image features scattered into the <|image_pad|> slots and the state token
// appended, 3-D position ids per sample, the decoder with DeepStack.
#include "vlm/model.h"

#include "core/config.h"
#include "core/error.h"
#include "core/log.h"
#include "vlm/position_ids.h"

namespace sensvla::vlm {
namespace {

constexpr int64_t kPadTokenId = 151643;  // <|endoftext|>: what padded slots embed (then masked)

int64_t merged_tokens(const Grid& g, int64_t merge) { return g[0] * (g[1] / merge) * (g[2] / merge); }

// Splits the batch's views over samples by their <|image_pad|> counts.
std::vector<std::vector<Grid>> grids_per_sample(const BackboneInput& in, int64_t image_token, int64_t merge) {
  std::vector<std::vector<Grid>> out(in.ids.size());
  size_t next = 0;
  for (size_t b = 0; b < in.ids.size(); ++b) {
    int64_t pads = std::count(in.ids[b].begin(), in.ids[b].end(), image_token), have = 0;
    while (have < pads && next < in.grids.size()) {
      have += merged_tokens(in.grids[next], merge);
      out[b].push_back(in.grids[next++]);
    }
    if (have != pads)
      throw_bad_input("sample " + std::to_string(b) + ": " + std::to_string(pads) +
                      " <|image_pad|> tokens do not match the views given (" + std::to_string(have) + " tokens)");
  }
  if (next != in.grids.size())
    throw_bad_input(std::to_string(in.grids.size() - next) + " view(s) left over after every prompt's image tokens");
  return out;
}

TokenLayout layout_of(const std::vector<int64_t>& ids, int64_t image_token, bool state) {
  TokenLayout l;
  int64_t n = static_cast<int64_t>(ids.size());
  for (int64_t i = 0; i < n;) {
    bool image = ids[i] == image_token;
    int64_t j = i;
    while (j < n && (ids[j] == image_token) == image) ++j;
    (image ? l.images : l.text).push_back({i, j});
    i = j;
  }
  l.state = state ? n : -1;
  l.length = n + (state ? 1 : 0);
  return l;
}

}  // namespace

Qwen3VLOptions options_from_config(const VlmConfig& config) {
  Qwen3VLOptions o;
  o.n_layers = config.n_layers;
  o.state_mlp_hidden = config.state_mlp_hidden;
  return o;
}

bool Qwen3VLImpl::owned_elsewhere(const std::string& name) {
  return name.rfind("state_mlp.", 0) == 0 || name.find(".lora_A.") != std::string::npos ||
         name.find(".lora_B.") != std::string::npos;
}

Qwen3VLImpl::Qwen3VLImpl(const Qwen3VLConfig& c, const Qwen3VLOptions& o) : config(c), options(o) {
  int64_t n = o.n_layers > 0 ? o.n_layers : c.text.num_hidden_layers;
  int64_t taps = static_cast<int64_t>(c.vision.deepstack_visual_indexes.size());
  int64_t least = o.partial_deepstack ? 1 : taps;
  if (n > c.text.num_hidden_layers || n < least)
    throw_bad_input("vlm.n_layers: expected " + std::to_string(least) + ".." +
                    std::to_string(c.text.num_hidden_layers) + " (DeepStack feeds the first " + std::to_string(taps) +
                    " blocks), found " + std::to_string(n));
  auto opts = torch::TensorOptions().dtype(o.dtype).device(o.device);
  model = register_module("model", std::make_shared<torch::nn::Module>());
  visual = model->register_module("visual", VisionModel(c.vision, opts));
  visual->exact_patch_embed = o.exact_patch_embed;
  language_model = model->register_module("language_model", TextModel(c.text, n, opts));
  if (o.lm_head && !c.tie_word_embeddings)
    lm_head = register_module("lm_head", Linear(c.text.hidden_size, c.text.vocab_size, false, opts));
  if (o.state_mlp_hidden > 0)
    state_mlp =
        register_module("state_mlp", StateMlp(kStateDim, o.state_mlp_hidden, c.text.hidden_size, o.device, o.seed));
}

torch::Tensor Qwen3VLImpl::logits(const torch::Tensor& hidden) {
  TORCH_CHECK(options.lm_head, "Qwen3VL::logits: the model was loaded without its output head (options.lm_head)");
  // Tied: lm_head is embed_tokens (transformers' _tied_weights_keys).
  return torch::linear(hidden, lm_head ? lm_head->weight : language_model->embed_tokens->weight);
}

BackboneOutput Qwen3VLImpl::forward(const BackboneInput& in, ForwardTrace* trace) {
  const int64_t b = static_cast<int64_t>(in.ids.size()), d = config.text.hidden_size;
  const int64_t image_token = config.image_token_id, merge = config.vision.spatial_merge_size;
  TORCH_CHECK(b >= 1, "BackboneInput: no samples");
  bool with_state = in.state.defined();
  TORCH_CHECK(!with_state || state_mlp, "BackboneInput: state given but the model has no state MLP");
  TORCH_CHECK(!with_state || (in.state.dim() == 2 && in.state.size(0) == b && in.state.size(1) == kStateDim),
              "state: expected [", b, ", ", kStateDim, "], found ", in.state.sizes());
  auto per_sample = grids_per_sample(in, image_token, merge);

  BackboneOutput out;
  int64_t t = 0;
  for (int64_t i = 0; i < b; ++i) {
    out.layout.push_back(layout_of(in.ids[i], image_token, with_state));
    t = std::max(t, out.layout.back().length);
  }
  auto ids = torch::full({b, t}, kPadTokenId, torch::kInt64);
  auto pos = torch::zeros({3, b, t}, torch::kInt64);
  auto mask = torch::zeros({b, t}, torch::kBool);
  for (int64_t i = 0; i < b; ++i) {
    int64_t n = static_cast<int64_t>(in.ids[i].size()), len = out.layout[i].length;
    ids[i].narrow(0, 0, n).copy_(torch::tensor(in.ids[i], torch::kInt64));
    auto index = rope_index(in.ids[i], per_sample[i], merge, image_token);
    pos.select(1, i).narrow(1, 0, n).copy_(index.position_ids);
    // The state token continues the text positions (t = h = w), like one
    // more text token; padding continues from there and is masked anyway.
    pos.select(1, i).narrow(1, n, t - n).copy_(torch::arange(index.next, index.next + t - n).expand({3, t - n}));
    mask[i].narrow(0, 0, len).fill_(true);
  }
  auto device = options.device;
  ids = ids.to(device);
  out.position_ids = pos.to(device);
  out.mask = mask.to(device);
  out.image_mask = ids == image_token;

  auto embeds = language_model->embed_tokens(ids).reshape({b * t, d});  // [B·T, D]
  std::vector<torch::Tensor> deepstack;
  if (!in.grids.empty()) {
    auto vision = in.vision ? *in.vision : visual(in.pixel_values, in.grids);
    auto rows = out.image_mask.reshape({-1}).nonzero().squeeze(1);
    embeds = embeds.index_copy(0, rows, vision.embeds.to(embeds.scalar_type()));
    if (trace) {
      trace->image_embeds = vision.embeds;
      trace->deepstack = vision.deepstack;
    }
    deepstack = std::move(vision.deepstack);
  }
  if (with_state) {
    std::vector<int64_t> rows;
    for (int64_t i = 0; i < b; ++i) rows.push_back(i * t + out.layout[i].state);
    auto state = state_mlp(in.state).to(embeds.scalar_type());  // [B, D]
    embeds = embeds.index_copy(0, torch::tensor(rows, torch::kInt64).to(device), state);
  }
  bool padded = std::any_of(out.layout.begin(), out.layout.end(), [&](const TokenLayout& l) { return l.length < t; });
  out.hidden = language_model(embeds.view({b, t, d}), out.position_ids, padded ? out.mask : torch::Tensor(),
                              out.image_mask, deepstack, trace ? &trace->hidden_states : nullptr);
  return out;
}

LoadedQwen3VL load_qwen3vl(const std::string& dir, const Qwen3VLOptions& options) {
  Qwen3VLConfig config = load_qwen3vl_config(dir);
  Checkpoint ckpt = Checkpoint::open(dir);
  LoadedQwen3VL loaded;
  loaded.model = Qwen3VL(config, options);
  int64_t n = loaded.model->n_layers();
  loaded.report = load_weights(*loaded.model, ckpt, qwen3vl_weight_table(config, n, options.lm_head), n,
                               options.dtype, options.device, &Qwen3VLImpl::owned_elsewhere);
  if (!loaded.report.unused.empty()) {
    std::string list;
    for (size_t i = 0; i < loaded.report.unused.size() && i < 8; ++i) list += (i ? ", " : "") + loaded.report.unused[i];
    SENSVLA_LOG(Warn) << dir << ": " << loaded.report.unused.size() << " checkpoint tensor(s) not used: " << list
                      << (loaded.report.unused.size() > 8 ? ", ..." : "");
  }
  return loaded;
}

}  // namespace sensvla::vlm
