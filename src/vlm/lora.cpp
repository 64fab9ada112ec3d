// LoRA linear, placement by module path, merge/unmerge and the PEFT-style
// adapter files. See lora.h for the names and the maths.
#include "vlm/lora.h"

#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "core/atomic_file.h"
#include "core/config.h"
#include "core/error.h"
#include "core/safetensors.h"

namespace sensvla::vlm {
namespace {

constexpr const char* kPeftPrefix = "base_model.model.";

// "model.language_model.layers.6.self_attn.q_proj" -> (6, "q_proj"); -1 when
// the path is not a decoder projection.
std::pair<int64_t, std::string> layer_and_target(const std::string& path) {
  auto at = path.rfind("layers.");
  if (at == std::string::npos) return {-1, ""};
  size_t digits = at + 7, end = digits;
  while (end < path.size() && std::isdigit(static_cast<unsigned char>(path[end]))) ++end;
  if (end == digits) return {-1, ""};
  auto dot = path.rfind('.');
  return {std::stoll(path.substr(digits, end - digits)), path.substr(dot + 1)};
}

std::vector<std::pair<std::string, LoraLinearImpl*>> lora_linears(torch::nn::Module& root) {
  std::vector<std::pair<std::string, LoraLinearImpl*>> out;
  for (const auto& item : root.named_modules("", false)) {
    if (auto* l = dynamic_cast<LoraLinearImpl*>(item.value().get())) out.emplace_back(item.key(), l);
  }
  return out;
}

// Parameters of root's children named in `modules`, by full path.
std::vector<std::pair<std::string, torch::Tensor>> extra_parameters(torch::nn::Module& root,
                                                                    const std::vector<std::string>& modules) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (const auto& p : root.named_parameters(true)) {
    for (const auto& m : modules)
      if (p.key().rfind(m + ".", 0) == 0) out.emplace_back(p.key(), p.value());
  }
  return out;
}

}  // namespace

LoraSpec lora_spec_from_config(const VlmConfig& config, int64_t n_layers) {
  LoraSpec spec;
  spec.rank = config.lora_rank;
  spec.alpha = config.lora_alpha;
  spec.dropout = config.lora_dropout;
  spec.targets = config.lora_targets;
  if (config.lora_layers > n_layers)
    throw_bad_input("vlm.lora_layers: expected at most n_layers = " + std::to_string(n_layers) + ", found " +
                    std::to_string(config.lora_layers));
  for (int64_t i = n_layers - config.lora_layers; i < n_layers; ++i) spec.layers.push_back(i);
  return spec;
}

LoraLinearImpl::LoraLinearImpl(int64_t in, int64_t out, const torch::TensorOptions& options) {
  weight = register_parameter("weight", torch::empty({out, in}, options), false);
}

void LoraLinearImpl::enable_lora(int64_t r, double alpha, double p, torch::Dtype dtype) {
  TORCH_CHECK(!has_lora(), "LoRA already enabled");
  TORCH_CHECK(r > 0, "LoRA rank must be positive");
  auto options = torch::TensorOptions().dtype(dtype).device(weight.device());
  int64_t in = weight.size(1), out = weight.size(0);
  double bound = 1.0 / std::sqrt(static_cast<double>(in));
  lora_A = register_module("lora_A", std::make_shared<torch::nn::Module>());
  lora_B = register_module("lora_B", std::make_shared<torch::nn::Module>());
  a = lora_A->register_parameter("weight", torch::empty({r, in}, options).uniform_(-bound, bound));
  b = lora_B->register_parameter("weight", torch::zeros({out, r}, options));
  rank = r;
  scale = alpha / static_cast<double>(r);
  dropout = p;
}

torch::Tensor LoraLinearImpl::forward(const torch::Tensor& x) {
  TORCH_CHECK(x.size(-1) == weight.size(1), "LoraLinear: expected ", weight.size(1), " input features, found ",
              x.size(-1));
  auto y = torch::linear(x, weight);
  if (!has_lora() || merged) return y;
  auto h = torch::dropout(x.to(a.scalar_type()), dropout, is_training());
  return y + (torch::linear(torch::linear(h, a), b) * scale).to(y.scalar_type());
}

void LoraLinearImpl::merge() {
  if (!has_lora() || merged) return;
  torch::NoGradGuard no_grad;
  weight.add_((torch::matmul(b, a) * scale).to(weight.scalar_type()));
  merged = true;
}

void LoraLinearImpl::unmerge() {
  if (!has_lora() || !merged) return;
  torch::NoGradGuard no_grad;
  weight.sub_((torch::matmul(b, a) * scale).to(weight.scalar_type()));
  merged = false;
}

int64_t apply_lora(torch::nn::Module& root, const LoraSpec& spec) {
  std::set<int64_t> layers(spec.layers.begin(), spec.layers.end());
  std::set<std::string> targets(spec.targets.begin(), spec.targets.end());
  std::set<int64_t> layers_hit;
  std::set<std::string> targets_hit;
  int64_t adapted = 0;
  for (auto& [path, linear] : lora_linears(root)) {
    auto [layer, target] = layer_and_target(path);
    if (!layers.count(layer) || !targets.count(target)) continue;
    linear->enable_lora(spec.rank, spec.alpha, spec.dropout, spec.dtype);
    layers_hit.insert(layer);
    targets_hit.insert(target);
    ++adapted;
  }
  for (int64_t l : layers)
    if (!layers_hit.count(l)) throw_bad_input("LoRA layer " + std::to_string(l) + ": no such decoder block is kept");
  for (const auto& t : targets)
    if (!targets_hit.count(t))
      throw_bad_input("LoRA target '" + t +
                      "': expected one of q_proj, k_proj, v_proj, o_proj, gate_proj, up_proj, down_proj");
  return adapted;
}

void merge_lora(torch::nn::Module& root) {
  for (auto& [path, linear] : lora_linears(root)) linear->merge();
}

void unmerge_lora(torch::nn::Module& root) {
  for (auto& [path, linear] : lora_linears(root)) linear->unmerge();
}

std::vector<std::pair<std::string, torch::Tensor>> lora_parameters(torch::nn::Module& root) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (auto& [path, linear] : lora_linears(root)) {
    if (!linear->has_lora()) continue;
    out.emplace_back(path + ".lora_A.weight", linear->a);
    out.emplace_back(path + ".lora_B.weight", linear->b);
  }
  return out;
}

void save_adapter(torch::nn::Module& root, const std::string& dir, const LoraSpec& spec,
                  const std::vector<std::string>& extra_modules) {
  std::filesystem::create_directories(dir);
  std::vector<NamedTensor> tensors;
  for (auto& [name, t] : lora_parameters(root)) tensors.push_back({kPeftPrefix + name, t.detach().to(torch::kFloat32)});
  for (auto& [name, t] : extra_parameters(root, extra_modules))
    tensors.push_back({kPeftPrefix + name, t.detach().to(torch::kFloat32)});
  if (tensors.empty()) throw_bad_input(dir + ": the model has no LoRA adapter to save");
  save_safetensors(dir + "/adapter_model.safetensors", tensors, {{"format", "pt"}});
  nlohmann::json config = {{"peft_type", "LORA"},
                           {"r", spec.rank},
                           {"lora_alpha", spec.alpha},
                           {"lora_dropout", spec.dropout},
                           {"target_modules", spec.targets},
                           {"layers_to_transform", spec.layers},
                           {"layers_pattern", "layers"},
                           {"bias", "none"},
                           {"modules_to_save", extra_modules},
                           {"base_model_name_or_path", ""},
                           {"task_type", nullptr}};
  write_file_atomic(dir + "/adapter_config.json", config.dump(2) + "\n");
}

namespace {

// PEFT LoraConfig fields whose non-default values change the maths or the
// placement in ways LoraLinear does not implement: refused, not ignored (an
// rsLoRA adapter read as plain LoRA would be scaled by alpha/r instead of
// alpha/sqrt(r) and run silently wrong).
void check_supported(const nlohmann::json& c, const std::string& path) {
  auto refuse = [&](const std::string& key, const std::string& why) {
    throw_bad_input(path + ": " + key + ": " + why + ", found " + c.at(key).dump());
  };
  auto is = [&](const char* key, auto value) { return c.contains(key) && !c.at(key).is_null() && c.at(key) == value; };
  auto non_empty = [&](const char* key) { return c.contains(key) && !c.at(key).is_null() && !c.at(key).empty(); };
  if (c.contains("peft_type") && c.at("peft_type") != "LORA") refuse("peft_type", "expected \"LORA\"");
  for (const char* key : {"use_rslora", "use_dora", "fan_in_fan_out", "lora_bias"})
    if (is(key, true)) refuse(key, "not supported (expected false)");
  if (c.contains("bias") && c.at("bias") != "none") refuse("bias", "not supported (expected \"none\")");
  for (const char* key : {"rank_pattern", "alpha_pattern"})
    if (non_empty(key)) refuse(key, "per-module ranks and alphas are not supported (expected {})");
  for (const char* key : {"layer_replication", "target_parameters", "trainable_token_indices"})
    if (non_empty(key)) refuse(key, "not supported (expected null)");
  if (c.contains("target_modules") && c.at("target_modules").is_string())
    refuse("target_modules", "a regular expression is not supported (expected a list of projection names)");
  if (c.contains("layers_pattern") && !c.at("layers_pattern").is_null()) {
    const auto& lp = c.at("layers_pattern");
    bool ok = lp == "layers" || (lp.is_array() && (lp.empty() || (lp.size() == 1 && lp[0] == "layers")));
    if (!ok) refuse("layers_pattern", "expected \"layers\" (the decoder's block list)");
  }
}

// layers_to_transform: a list, one index, or null / absent (PEFT: every
// block; here: every kept block, `kept`).
std::vector<int64_t> config_layers(const nlohmann::json& c, const std::set<int64_t>& kept) {
  if (!c.contains("layers_to_transform") || c.at("layers_to_transform").is_null())
    return {kept.begin(), kept.end()};
  const auto& v = c.at("layers_to_transform");
  if (v.is_number_integer()) return {v.get<int64_t>()};
  return v.get<std::vector<int64_t>>();
}

}  // namespace

LoraSpec load_adapter(torch::nn::Module& root, const std::string& dir, const std::vector<std::string>& extra_modules) {
  const std::string config_path = dir + "/adapter_config.json";
  nlohmann::json config;
  try {
    config = nlohmann::json::parse(read_file(config_path));
    check_supported(config, config_path);
    std::set<int64_t> kept;
    for (auto& [path, linear] : lora_linears(root)) kept.insert(layer_and_target(path).first);
    kept.erase(-1);
    LoraSpec spec;
    spec.rank = config.at("r").get<int64_t>();
    spec.alpha = config.at("lora_alpha").get<double>();
    spec.dropout = config.at("lora_dropout").get<double>();
    spec.targets = config.at("target_modules").get<std::vector<std::string>>();
    // Blocks past the kept ones (a truncated backbone) carry adapters that
    // cannot change its output: they are left out, and their tensors are
    // skipped by name like the checkpoint's dropped blocks.
    const int64_t n_kept = kept.empty() ? 0 : *kept.rbegin() + 1;
    for (int64_t l : config_layers(config, kept))
      if (l < n_kept) spec.layers.push_back(l);
    if (lora_parameters(root).empty()) apply_lora(root, spec);

    std::map<std::string, torch::Tensor> expected;
    for (auto& [name, t] : lora_parameters(root)) expected[kPeftPrefix + name] = t;
    for (auto& [name, t] : extra_parameters(root, extra_modules)) expected[kPeftPrefix + name] = t;
    auto file = SafetensorsFile::open(dir + "/adapter_model.safetensors");
    for (const auto& name : file->names()) {
      if (expected.count(name)) continue;
      const bool lora = name.find(".lora_") != std::string::npos;
      if (lora && layer_and_target(name.substr(0, name.find(".lora_"))).first >= n_kept) continue;  // a dropped block's
      throw_bad_input(file->path() + ": tensor '" + name + "' matches no adapter parameter");
    }
    torch::NoGradGuard no_grad;
    for (auto& [name, param] : expected) {
      if (!file->contains(name)) throw_bad_input(file->path() + ": tensor '" + name + "' is missing");
      auto src = file->tensor(name);
      if (src.sizes() != param.sizes())
        throw_bad_input(file->path() + ": tensor '" + name + "': expected shape " + c10::str(param.sizes()) +
                        ", found " + c10::str(src.sizes()));
      param.copy_(src);
    }
    return spec;
  } catch (const nlohmann::json::exception& e) {
    throw_bad_input(config_path + ": " + e.what());
  }
}

}  // namespace sensvla::vlm
