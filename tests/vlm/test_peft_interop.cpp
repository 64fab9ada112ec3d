// LoRA adapter files against Hugging Face peft (label `interop`, issue 36),
// on a tiny random Qwen3-VL checkpoint that transformers creates and saves:
//  (a) an adapter written by vlm::save_adapter (LoRA on the trainer's
//      placement, lora_spec_from_config, with non-zero B, and the state MLP as
//      modules_to_save) loads in PeftModel.from_pretrained on transformers'
//      Qwen3VLForConditionalGeneration and gives our hidden states;
//  (b) an adapter written by peft (get_peft_model with the same placement,
//      random non-zero A and B, save_pretrained) loads through
//      vlm::load_adapter and gives peft's hidden states.
// Compared per prompt (two text-only, one with one view, one with two views
// of different sizes): every hidden state of transformers'
// output_hidden_states (ForwardTrace), and the adapter's change to the final
// one (adapted − base on each side, so that a base-model difference and an
// adapter difference are told apart); and the state MLP's output.
// Tolerance: fp32, max |ours − theirs| ≤ 1e-4 · max |theirs|.
// state_mlp is ours, not a transformers module: on the plain transformers
// model PEFT loads every LoRA tensor and reports the four state_mlp tensors
// as "unexpected adapter keys" (a UserWarning, not an error); on a model that
// carries a module of that name, modules_to_save loads them (both checked).
// Inputs (ids, pixel values, grids) are ours, passed to transformers as they
// are, so preprocessing parity is not part of this test.
// Skipped when the build has no reference Python (scripts/setup.sh). The
// PeftAdapterConfig tests need no Python: how load_adapter reads the
// adapter_config.json fields PEFT writes.
#include <gtest/gtest.h>

#include <ATen/CPUGeneratorImpl.h>

#include <cstdio>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>

#include "core/atomic_file.h"
#include "core/config.h"
#include "core/safetensors.h"
#include "test_util.h"
#include "vlm/lora.h"
#include "vlm_test_util.h"

namespace sensvla::vlm {
namespace {

using nlohmann::json;
using sensvla::testing::error_of;
using sensvla::testing::reference_python;
using sensvla::testing::run_reference;
using sensvla::testing::TempDir;

#define REQUIRE_PYTHON() \
  if (reference_python().empty()) GTEST_SKIP() << "no reference Python environment (run scripts/setup.sh)"

constexpr int64_t kStateHidden = 32;
constexpr double kTolerance = 1e-4;  // relative to the reference tensor's largest magnitude

// The transformers-made base checkpoint, created once per process.
const std::string& base_dir() {
  static TempDir dir;
  static const bool made = [] {
    auto r = run_reference("peft_ref.py make-base " + dir.path() + " --seed 3");
    if (r.exit_code != 0) ADD_FAILURE() << "peft_ref.py make-base: " << r.err;
    return r.exit_code == 0;
  }();
  static const std::string path = made ? dir.path() : std::string();
  return path;
}

Qwen3VLOptions options(uint64_t seed) {
  Qwen3VLOptions o;  // every block, float32, CPU
  o.state_mlp_hidden = kStateHidden;
  o.seed = seed;
  return o;
}

// Two text-only prompts, one with one view, one with two views of different sizes.
std::vector<BackboneInput> prompts(const Qwen3VLConfig& c) {
  using testing::sample_input;
  return {sample_input(c, {}, 9, 1, false), sample_input(c, {}, 3, 2, false),
          sample_input(c, {{64, 96}}, 5, 3, false), sample_input(c, {{96, 64}, {80, 80}}, 4, 4, false)};
}

torch::Tensor state_input() {
  auto gen = at::detail::createCPUGenerator(21);
  return torch::randn({3, kStateDim}, gen, torch::kFloat32);
}

void write_inputs(const std::string& path, const std::vector<BackboneInput>& in) {
  std::vector<NamedTensor> t;
  for (size_t k = 0; k < in.size(); ++k) {
    const std::string s = std::to_string(k);
    t.push_back({"input_ids." + s, torch::tensor(in[k].ids[0], torch::kInt64)});
    if (in[k].grids.empty()) continue;
    std::vector<int64_t> thw;
    for (const auto& g : in[k].grids) thw.insert(thw.end(), g.begin(), g.end());
    t.push_back({"pixel_values." + s, in[k].pixel_values});
    t.push_back({"image_grid_thw." + s, torch::tensor(thw, torch::kInt64).view({-1, 3})});
  }
  t.push_back({"state", state_input()});
  save_safetensors(path, t);
}

// Our side, in the layout peft_ref.py writes.
std::map<std::string, torch::Tensor> our_outputs(Qwen3VL& m, Qwen3VL& base, const std::vector<BackboneInput>& in) {
  torch::NoGradGuard no_grad;
  m->eval();
  base->eval();
  std::map<std::string, torch::Tensor> out;
  for (size_t k = 0; k < in.size(); ++k) {
    const std::string s = std::to_string(k);
    ForwardTrace trace;
    m->forward(in[k], &trace);
    for (size_t i = 0; i < trace.hidden_states.size(); ++i)
      out["hidden_states." + s + "." + std::to_string(i)] = trace.hidden_states[i][0];
    out["hidden." + s] = trace.hidden_states.back()[0];
    out["base_hidden." + s] = base->forward(in[k]).hidden[0];
  }
  out["state_mlp"] = m->state_mlp(state_input());
  return out;
}

double max_abs(const torch::Tensor& t) { return t.abs().max().item<double>(); }
double rel_error(const torch::Tensor& ours, const torch::Tensor& theirs) {
  return max_abs(ours.to(torch::kFloat32) - theirs) / std::max(max_abs(theirs), 1e-12);
}

struct Errors {
  double hidden_states = 0, last = 0, base = 0, delta = 0, state = 0;
  double delta_size = 1e9;  // smallest max|adapted − base| / max|base| over prompts
};

// Compares every tensor peft_ref.py wrote with ours; prints the largest errors.
Errors compare(const std::map<std::string, torch::Tensor>& ours, const std::string& reference_file,
               size_t n_prompts, const std::string& what) {
  auto ref = SafetensorsFile::open(reference_file);
  Errors e;
  for (const auto& name : ref->names()) {
    if (!ours.count(name)) {
      ADD_FAILURE() << what << ": the reference wrote '" << name << "', which we do not have";
      continue;
    }
    auto theirs = ref->tensor(name);
    EXPECT_EQ(ours.at(name).sizes(), theirs.sizes()) << what << ": " << name;
    if (ours.at(name).sizes() != theirs.sizes()) continue;
    double err = rel_error(ours.at(name), theirs);
    EXPECT_LE(err, kTolerance) << what << ": " << name;
    // Per tensor, for the parity figures: the absolute error beside the scale it is judged against.
    std::printf("%s: %s max |ours - theirs| %.2e, max |theirs| %.2e\n", what.c_str(), name.c_str(),
                max_abs(ours.at(name).to(torch::kFloat32) - theirs), max_abs(theirs));
    double& slot = name.rfind("hidden_states.", 0) == 0 ? e.hidden_states : name == "state_mlp" ? e.state : e.base;
    slot = std::max(slot, err);
  }
  std::set<std::string> names;
  for (const auto& n : ref->names()) names.insert(n);
  for (const auto& [n, t] : ours)
    if (n.rfind("hidden_states.", 0) == 0 && !names.count(n)) ADD_FAILURE() << what << ": the reference lacks " << n;
  for (size_t k = 0; k < n_prompts; ++k) {
    const std::string s = std::to_string(k);
    // The last of output_hidden_states is the final normed state.
    std::string last;
    for (size_t i = 0; names.count("hidden_states." + s + "." + std::to_string(i)); ++i)
      last = "hidden_states." + s + "." + std::to_string(i);
    if (last.empty() || !names.count("base_hidden." + s)) {
      ADD_FAILURE() << what << ": prompt " << k << " missing from the reference's output";
      continue;
    }
    e.last = std::max(e.last, rel_error(ours.at("hidden." + s), ref->tensor(last)));
    auto theirs = ref->tensor(last) - ref->tensor("base_hidden." + s);
    auto mine = ours.at("hidden." + s) - ours.at("base_hidden." + s);
    double err = rel_error(mine, theirs);
    EXPECT_LE(err, kTolerance) << what << ": adapter delta, prompt " << k;
    e.delta = std::max(e.delta, err);
    e.delta_size = std::min(e.delta_size, max_abs(theirs) / max_abs(ref->tensor("base_hidden." + s)));
  }
  // The adapter must matter, or the comparison shows nothing.
  EXPECT_GT(e.delta_size, 0.05) << what << ": the adapter barely changes the hidden states";
  EXPECT_TRUE(ref->contains("state_mlp")) << what;
  std::printf("%s: largest relative error: hidden_states %.2e (final %.2e), base final %.2e, adapter delta %.2e, "
              "state_mlp %.2e (the adapter moves the final state by >= %.2f of its scale)\n",
              what.c_str(), e.hidden_states, e.last, e.base, e.delta, e.state, e.delta_size);
  return e;
}

// Our adapter paths as peft names its LoRA modules.
std::vector<std::string> peft_module_names(Qwen3VL& m) {
  std::vector<std::string> names;
  for (auto& [name, t] : lora_parameters(*m))
    if (name.size() > 14 && name.compare(name.size() - 14, 14, ".lora_A.weight") == 0)
      names.push_back("base_model.model." + name.substr(0, name.size() - 14));
  std::sort(names.begin(), names.end());
  return names;
}

// The trainer's placement (lora_spec_from_config) on every kept block.
LoraSpec trainer_spec(int64_t n_layers) {
  VlmConfig c;
  c.lora_rank = 4;
  c.lora_alpha = 8;
  c.lora_dropout = 0.05;
  c.lora_layers = 2;
  return lora_spec_from_config(c, n_layers);
}

TEST(PeftInterop, OurAdapterLoadsInPeft) {
  REQUIRE_PYTHON();
  const std::string& base = base_dir();
  ASSERT_FALSE(base.empty());
  TempDir tmp;
  auto m = load_qwen3vl(base, options(5)).model;
  auto plain = load_qwen3vl(base, options(5)).model;
  auto spec = trainer_spec(m->n_layers());
  ASSERT_EQ(apply_lora(*m, spec), 2 * 7);
  {
    // A trained-looking adapter (B = 0 would make it invisible), drawn from
    // a seeded generator so that the figures repeat (enable_lora's A comes
    // from the global one).
    torch::NoGradGuard no_grad;
    auto gen = at::detail::createCPUGenerator(8);
    for (auto& [name, t] : lora_parameters(*m)) {
      double bound = 1.0 / std::sqrt(double(t.size(1)));
      if (name.find(".lora_A.") != std::string::npos)
        t.copy_(torch::rand(t.sizes(), gen, torch::kFloat32) * (2 * bound) - bound);
      else
        t.copy_(torch::randn(t.sizes(), gen, torch::kFloat32) * (0.5 * bound));
    }
  }
  const std::string adapter = tmp.file("adapter");
  save_adapter(*m, adapter, spec, {"state_mlp"});
  auto in = prompts(m->config);
  write_inputs(tmp.file("inputs.safetensors"), in);
  auto res = run_reference("peft_ref.py load " + base + " " + adapter + " " + tmp.file("inputs.safetensors") + " " +
                           tmp.file("theirs.safetensors"));
  ASSERT_EQ(res.exit_code, 0) << res.err;
  json r = json::parse(res.out);

  // On the plain transformers model, which has no state_mlp: every LoRA
  // tensor loads, and the state MLP's four are peft's "unexpected adapter
  // keys" (a warning, not an error).
  const std::vector<std::string> state_keys = {
      "base_model.model.state_mlp.fc1.bias", "base_model.model.state_mlp.fc1.weight",
      "base_model.model.state_mlp.fc2.bias", "base_model.model.state_mlp.fc2.weight"};
  EXPECT_EQ(r["plain"]["missing"], json::array()) << r["plain"].dump();
  EXPECT_EQ(r["plain"]["unexpected"].get<std::vector<std::string>>(), state_keys);
  EXPECT_EQ(r["plain"]["matched"], 4 * 7);
  EXPECT_TRUE(r["plain"]["loaded_equal"].get<bool>());
  // With our state MLP attached, modules_to_save takes all of it, silently.
  EXPECT_EQ(r["with_state_mlp"]["missing"], json::array()) << r["with_state_mlp"].dump();
  EXPECT_EQ(r["with_state_mlp"]["unexpected"], json::array()) << r["with_state_mlp"].dump();
  EXPECT_EQ(r["with_state_mlp"]["matched"], 4 * 7 + 4);
  EXPECT_TRUE(r["with_state_mlp"]["loaded_equal"].get<bool>());
  for (const auto& w : r["with_state_mlp"]["warnings"])
    EXPECT_EQ(w.get<std::string>().find("adapter keys"), std::string::npos) << w;
  EXPECT_EQ(r["lora_modules"].get<std::vector<std::string>>(), peft_module_names(m));
  EXPECT_EQ(r["config"]["layers_to_transform"].get<std::vector<int64_t>>(), spec.layers);

  compare(our_outputs(m, plain, in), tmp.file("theirs.safetensors"), in.size(), "ours -> peft");
}

TEST(PeftInterop, PeftAdapterLoadsInOurs) {
  REQUIRE_PYTHON();
  const std::string& base = base_dir();
  ASSERT_FALSE(base.empty());
  TempDir tmp;
  auto m = load_qwen3vl(base, options(77)).model;  // its state MLP is overwritten by the file
  auto plain = load_qwen3vl(base, options(77)).model;
  auto want = trainer_spec(m->n_layers());
  want.rank = 8;
  want.alpha = 32;  // scale 4, not the 2 of the other direction
  std::string targets;
  for (const auto& t : want.targets) targets += (targets.empty() ? "" : ",") + t;
  std::string layers;
  for (int64_t l : want.layers) layers += (layers.empty() ? "" : ",") + std::to_string(l);
  const std::string adapter = tmp.file("adapter");
  auto in = prompts(m->config);
  write_inputs(tmp.file("inputs.safetensors"), in);
  auto res = run_reference("peft_ref.py save " + base + " " + adapter + " " + tmp.file("inputs.safetensors") + " " +
                           tmp.file("theirs.safetensors") + " --r 8 --alpha 32 --dropout 0.05 --targets " + targets +
                           " --layers " + layers + " --state-hidden " + std::to_string(kStateHidden) + " --seed 11");
  ASSERT_EQ(res.exit_code, 0) << res.err;
  json r = json::parse(res.out);
  EXPECT_EQ(r["saved"].size(), 4u * 7 + 4) << r["saved"].dump();

  auto spec = load_adapter(*m, adapter, {"state_mlp"});
  EXPECT_EQ(spec.rank, 8);
  EXPECT_EQ(spec.alpha, 32.0);
  EXPECT_EQ(spec.layers, want.layers);
  std::sort(want.targets.begin(), want.targets.end());
  std::sort(spec.targets.begin(), spec.targets.end());
  EXPECT_EQ(spec.targets, want.targets);
  EXPECT_EQ(r["lora_modules"].get<std::vector<std::string>>(), peft_module_names(m));

  compare(our_outputs(m, plain, in), tmp.file("theirs.safetensors"), in.size(), "peft -> ours");
}

// An adapter on blocks 2 and 3 of our own tiny checkpoint (4 blocks), with
// adapter_config.json edited by `edit`.
std::string adapter_with(const TempDir& tmp, const std::function<void(json&)>& edit) {
  auto m = load_qwen3vl(testing::write_tiny(tmp.file("ckpt")), options(1)).model;
  auto spec = trainer_spec(m->n_layers());
  apply_lora(*m, spec);
  const std::string dir = tmp.file("adapter");
  save_adapter(*m, dir, spec, {"state_mlp"});
  json c = json::parse(read_file(dir + "/adapter_config.json"));
  edit(c);
  write_file_atomic(dir + "/adapter_config.json", c.dump());
  return dir;
}

TEST(PeftAdapterConfig, RefusesOptionsLoraLinearDoesNotImplement) {
  const std::vector<std::pair<std::string, json>> cases = {
      {"use_rslora", true},
      {"use_dora", true},
      {"rank_pattern", {{"q_proj", 8}}},
      {"alpha_pattern", {{"q_proj", 2}}},
      {"bias", "all"},
      {"lora_bias", true},
      {"fan_in_fan_out", true},
      {"target_modules", ".*q_proj"},
      {"layers_pattern", "h"},
      {"peft_type", "IA3"}};
  for (const auto& [key, value] : cases) {
    TempDir tmp;
    auto dir = adapter_with(tmp, [&](json& c) { c[key] = value; });
    auto m = load_qwen3vl(tmp.file("ckpt"), options(1)).model;
    auto err = error_of([&] { load_adapter(*m, dir, {"state_mlp"}); });
    EXPECT_NE(err.find("adapter_config.json: " + key + ": "), std::string::npos) << key << ": " << err;
  }
  // PEFT's defaults for the same keys are accepted.
  TempDir tmp;
  auto dir = adapter_with(tmp, [](json& c) {
    c.update({{"use_rslora", false}, {"use_dora", false}, {"rank_pattern", json::object()},
              {"alpha_pattern", json::object()}, {"lora_bias", false}, {"fan_in_fan_out", false},
              {"layers_pattern", "layers"}, {"layer_replication", nullptr}, {"target_parameters", nullptr}});
  });
  auto m = load_qwen3vl(tmp.file("ckpt"), options(1)).model;
  EXPECT_EQ(load_adapter(*m, dir, {"state_mlp"}).layers, (std::vector<int64_t>{2, 3}));
}

TEST(PeftAdapterConfig, LayersAsOneIndexNullOrBeyondATruncatedBackbone) {
  {
    TempDir tmp;  // one index, as PEFT allows
    auto dir = adapter_with(tmp, [](json& c) { c["layers_to_transform"] = 3; });
    auto m = load_qwen3vl(tmp.file("ckpt"), options(1)).model;
    // The file holds block 2's tensors too, which the config no longer names.
    auto err = error_of([&] { load_adapter(*m, dir, {"state_mlp"}); });
    EXPECT_NE(err.find("layers.2."), std::string::npos) << err;
    EXPECT_NE(err.find("matches no adapter parameter"), std::string::npos) << err;
  }
  {
    TempDir tmp;  // null: every block (PEFT), every kept block (here)
    auto dir = adapter_with(tmp, [](json& c) { c["layers_to_transform"] = nullptr; });
    auto m = load_qwen3vl(tmp.file("ckpt"), options(1)).model;
    auto err = error_of([&] { load_adapter(*m, dir, {"state_mlp"}); });
    EXPECT_NE(err.find("layers.0."), std::string::npos) << err;
    EXPECT_NE(err.find("is missing"), std::string::npos) << err;
  }
  TempDir tmp;  // blocks 2, 3 into the first 3 blocks: block 3's adapter is skipped
  auto dir = adapter_with(tmp, [](json&) {});
  auto opts = options(1);
  opts.n_layers = 3;
  auto m = load_qwen3vl(tmp.file("ckpt"), opts).model;
  auto spec = load_adapter(*m, dir, {"state_mlp"});
  EXPECT_EQ(spec.layers, (std::vector<int64_t>{2}));
  auto file = SafetensorsFile::open(dir + "/adapter_model.safetensors");
  auto params = lora_parameters(*m);
  EXPECT_EQ(params.size(), 2u * 7);
  for (auto& [name, t] : params) EXPECT_TRUE(torch::equal(t, file->tensor("base_model.model." + name))) << name;
}

}  // namespace
}  // namespace sensvla::vlm
