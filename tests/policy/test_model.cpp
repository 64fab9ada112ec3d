// PolicyModel on the tiny config: which parameters exist and train, the
// modality masks against explicit references, a whole tiny model
// overfitting one batch, and the checkpoint directory (round trip, EMA
// preference, strict loading).
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <map>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/safetensors.h"
#include "policy/checkpoint.h"
#include "policy/model.h"
#include "policy_test_util.h"
#include "vlm/image_preprocess.h"
#include "vlm/position_ids.h"

namespace sensvla::policy {
namespace {

using sensvla::testing::error_of;
using sensvla::testing::TempDir;
using testing::tiny_config;
using testing::write_tiny_vlm;

// B samples: sample 0 with two views, sample 1 (if any) with the front view only.
ModelInput batch_input(const vlm::Qwen3VLConfig& c, int64_t b, int64_t history_length, uint64_t seed) {
  torch::manual_seed(seed);
  ModelInput in;
  std::vector<torch::Tensor> views;
  std::vector<int64_t> per_sample;
  for (int64_t i = 0; i < b; ++i) {
    int64_t n = i == 0 ? 2 : 1;
    for (int64_t v = 0; v < n; ++v)
      views.push_back(torch::randint(0, 256, {64, 96, 3}, torch::kInt64).to(torch::kUInt8));
    per_sample.push_back(n);
  }
  auto pre = vlm::preprocess_views(views, c.image);
  in.vlm.pixel_values = pre.pixel_values;
  in.vlm.grids = pre.grids;
  size_t g = 0;
  for (int64_t i = 0; i < b; ++i) {
    std::vector<vlm::Grid> grids(pre.grids.begin() + static_cast<long>(g),
                                 pre.grids.begin() + static_cast<long>(g + static_cast<size_t>(per_sample[i])));
    g += static_cast<size_t>(per_sample[i]);
    std::vector<int64_t> text = {1000 + i, 2000, 3000 + 7 * i};
    in.vlm.ids.push_back(vlm::build_prompt_ids(text, grids, c.vision.spatial_merge_size));
  }
  in.vlm.state = torch::randn({b, 20});
  in.history = torch::randn({b, history_length, 20});
  return in;
}

struct TinyModel : ::testing::Test {
  TempDir tmp;
  Config config = tiny_config(write_tiny_vlm(tmp.path()));
  PolicyModel baseline = build_policy_model(config, ModelKind::Baseline, torch::kCPU);
};

TEST_F(TinyModel, BaselineHasNoBevParametersAndOnlyVlmCrossSources) {
  for (const auto& p : baseline->named_parameters()) {
    const std::string& n = p.key();
    EXPECT_EQ(n.find("bev"), std::string::npos) << n;
    EXPECT_FALSE(n.size() >= 5 && n.compare(n.size() - 5, 5, ".gate") == 0) << n;  // not gate_proj of the VLM
  }
  EXPECT_EQ(baseline->named_children().size(), 4u);  // vlm, context_proj, history, expert
  EXPECT_FALSE(baseline->expert->reads_bev());
  EXPECT_EQ(baseline->expert->layers->size(), 5u);
}

TEST_F(TinyModel, PolicyParametersAreTheTrainableOnes) {
  auto params = baseline->policy_parameters();
  bool lora = false, state_mlp = false;
  for (const auto& [name, p] : params) {
    EXPECT_TRUE(name.rfind("vlm.", 0) != 0 || vlm::Qwen3VLImpl::owned_elsewhere(name.substr(4))) << name;
    lora |= name.find(".lora_B.") != std::string::npos;
    state_mlp |= name.rfind("vlm.state_mlp.", 0) == 0;
  }
  EXPECT_TRUE(lora);
  EXPECT_TRUE(state_mlp);
  // The last lora_layers (2) of 3 kept blocks carry adapters, block 0 none.
  for (const auto& [name, p] : params) EXPECT_EQ(name.find("layers.0.self_attn.q_proj.lora"), std::string::npos);

  auto in = batch_input(baseline->vlm->config, 2, 10, 1);
  baseline->train();
  baseline->loss(in, torch::randn({2, 10, 6})).backward();
  for (const auto& [name, p] : params) {
    if (name.find(".lora_A.") != std::string::npos) continue;  // B = 0 at init: A gets no gradient yet
    ASSERT_TRUE(p.grad().defined()) << name;
    EXPECT_GT(p.grad().abs().sum().item<double>(), 0.0) << name;
  }
  for (const auto& p : baseline->vlm->named_parameters()) {
    if (!vlm::Qwen3VLImpl::owned_elsewhere(p.key())) {
      EXPECT_FALSE(p.value().grad().defined()) << p.key();
    }
  }
}

TEST_F(TinyModel, NoStateHistEqualsContextWithoutHistoryTokens) {
  baseline->eval();
  torch::NoGradGuard ng;
  auto in = batch_input(baseline->vlm->config, 2, 10, 2);
  auto noise = torch::randn({2, 10, 6});
  auto masked_in = in;
  apply_ablation(masked_in, parse_ablation("no-state-hist"), baseline->vlm->config);
  auto masked = baseline->sample(masked_in, noise);
  // Reference: the same context with the history tokens cut off.
  auto ctx = baseline->encode(in);
  const int64_t th = baseline->history->tokens();
  const int64_t tc = ctx.context.size(1) - th;
  ctx.context = ctx.context.narrow(1, 0, tc);
  ctx.context_mask = ctx.context_mask.narrow(1, 0, tc);
  EXPECT_TRUE(torch::allclose(masked, baseline->solve(ctx, noise), 0, 1e-5));
  EXPECT_FALSE(torch::allclose(masked, baseline->sample(in, noise)));
}

TEST_F(TinyModel, NoCamRemovesEveryImageToken) {
  auto in = batch_input(baseline->vlm->config, 2, 10, 3);
  apply_ablation(in, parse_ablation("no-cam"), baseline->vlm->config);
  EXPECT_FALSE(in.vlm.pixel_values.defined());
  EXPECT_TRUE(in.vlm.grids.empty());
  torch::NoGradGuard ng;
  auto out = baseline->vlm(in.vlm);
  EXPECT_EQ(out.image_mask.sum().item<int64_t>(), 0);
  for (const auto& l : out.layout) EXPECT_TRUE(l.images.empty());
  // The same prompt built without views from the start.
  auto ids = vlm::build_prompt_ids({1000, 2000, 3000}, {}, 2);
  EXPECT_EQ(in.vlm.ids[0], ids);
}

TEST_F(TinyModel, TinyModelOverfitsOneBatch) {
  baseline->train();
  auto in = batch_input(baseline->vlm->config, 2, 10, 4);
  torch::manual_seed(5);
  auto actions = torch::randn({2, 10, 6});
  auto targets = flow_targets(actions, torch::randn({2, 10, 6}), sample_beta(2, 2, 5));
  std::vector<torch::Tensor> params;
  for (auto& [n, p] : baseline->policy_parameters()) params.push_back(p);
  torch::optim::Adam opt(params, torch::optim::AdamOptions(2e-3));
  double first = 0, last = 1e30;
  for (int step = 0; step < 300; ++step) {
    opt.zero_grad();
    auto loss = baseline->loss(in, targets);
    loss.backward();
    opt.step();
    // Adam can spike on any single step; judge the best of the last 20.
    if (step == 0) first = loss.item<double>();
    if (step >= 280) last = std::min(last, loss.item<double>());
  }
  EXPECT_LT(last, 1e-2 * first) << "first " << first << " last " << last;
}

TEST_F(TinyModel, CheckpointRoundTripGivesTheSameChunk) {
  std::string dir = tmp.path() + "/ckpt";
  save_policy_checkpoint(baseline, testing::tiny_stats(), dir);
  auto state = read_policy_state(dir);
  EXPECT_EQ(state.kind, ModelKind::Baseline);
  EXPECT_EQ(state.config.expert.width, config.expert.width);
  EXPECT_EQ(state.stats.action.mean, testing::tiny_stats().action.mean);
  auto loaded = load_policy_model(state, torch::kCPU);
  auto a = baseline->policy_parameters(), b = loaded->policy_parameters();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(torch::equal(a[i].second, b[i].second)) << a[i].first;
  baseline->eval();
  loaded->eval();
  torch::NoGradGuard ng;
  auto in = batch_input(baseline->vlm->config, 1, 10, 6);
  auto noise = torch::randn({1, 10, 6});
  EXPECT_TRUE(torch::allclose(baseline->sample(in, noise), loaded->sample(in, noise), 0, 1e-6));
}

TEST_F(TinyModel, LoadingPrefersEmaWeights) {
  std::string dir = tmp.path() + "/ckpt";
  SaveOptions options;
  for (auto& [n, p] : baseline->policy_parameters()) options.ema.emplace_back(n, torch::full_like(p, 0.125));
  options.extra = {{"step", 42}};
  save_policy_checkpoint(baseline, testing::tiny_stats(), dir, options);
  auto state = read_policy_state(dir);
  EXPECT_EQ(state.json.at("step"), 42);
  auto model = build_policy_model(state.config, state.kind, torch::kCPU, state.vlm_dir);
  auto params = model->policy_parameters();
  EXPECT_EQ(load_policy_weights(model, dir + "/weights.safetensors"), static_cast<int64_t>(params.size()));
  for (auto& [n, p] : params) EXPECT_TRUE(torch::all(p == 0.125).item<bool>()) << n;
  EXPECT_EQ(load_policy_weights(model, dir + "/weights.safetensors", false), 0);
  EXPECT_TRUE(torch::equal(params[0].second, baseline->policy_parameters()[0].second));
}

// Rewrites the weights file through `edit`.
void edit_weights(const std::string& path, const std::function<void(std::map<std::string, torch::Tensor>&)>& edit) {
  std::map<std::string, torch::Tensor> t;
  {
    auto f = SafetensorsFile::open(path);
    for (const auto& n : f->names()) t[n] = f->tensor(n).clone();
  }
  edit(t);
  std::vector<NamedTensor> out;
  for (auto& [n, x] : t) out.push_back({n, x});
  save_safetensors(path, out);
}

TEST_F(TinyModel, StrictLoadingNamesTheKey) {
  std::string dir = tmp.path() + "/ckpt", w = dir + "/weights.safetensors";
  save_policy_checkpoint(baseline, testing::tiny_stats(), dir);
  auto load = [&] { load_policy_weights(baseline, w); };
  edit_weights(w, [](auto& t) { t.erase("expert.out_proj.bias"); });
  EXPECT_NE(error_of(load).find("'expert.out_proj.bias': missing"), std::string::npos) << error_of(load);
  save_policy_checkpoint(baseline, testing::tiny_stats(), dir);
  edit_weights(w, [](auto& t) { t["expert.out_proj.bias"] = torch::zeros({7}); });
  EXPECT_NE(error_of(load).find("expected shape [6], found [7]"), std::string::npos) << error_of(load);
  save_policy_checkpoint(baseline, testing::tiny_stats(), dir);
  edit_weights(w, [](auto& t) { t["bev_tokenizer.proj.weight"] = torch::zeros({2}); });
  EXPECT_NE(error_of(load).find("'bev_tokenizer.proj.weight'"), std::string::npos) << error_of(load);
  save_policy_checkpoint(baseline, testing::tiny_stats(), dir);
  edit_weights(w, [](auto& t) { t["expert.out_proj.bias"][0] = NAN; });
  EXPECT_NE(error_of(load).find("non-finite"), std::string::npos) << error_of(load);
}

TEST_F(TinyModel, StateFileErrorsNameFileAndKey) {
  std::string dir = tmp.path() + "/ckpt";
  save_policy_checkpoint(baseline, testing::tiny_stats(), dir);
  auto state = nlohmann::json::parse(read_file(dir + "/state.json"));
  auto expect_error = [&](nlohmann::json j, const std::string& needle) {
    write_file_atomic(dir + "/state.json", j.dump());
    auto e = error_of([&] { read_policy_state(dir); });
    EXPECT_NE(e.find(needle), std::string::npos) << e;
    EXPECT_NE(e.find("state.json"), std::string::npos) << e;
  };
  auto j = state;
  j["format"] = "other";
  expect_error(j, "key 'format'");
  j = state;
  j.erase("norm_stats");
  expect_error(j, "key 'norm_stats': missing");
  j = state;
  j["model"] = "sensvla";
  expect_error(j, "key 'bev_encoder'");
  j = state;
  j["config"]["expert"]["widht"] = 3;
  expect_error(j, "widht");
  write_file_atomic(dir + "/state.json", "{\"format\": ");
  EXPECT_NE(error_of([&] { read_policy_state(dir); }).find("malformed JSON"), std::string::npos);
}

}  // namespace
}  // namespace sensvla::policy

namespace sensvla::policy {
namespace {

struct TinySensVla : ::testing::Test {
  TempDir tmp;
  Config config = tiny_config(write_tiny_vlm(tmp.path()));
  std::string bev_dir = testing::write_tiny_bev(tmp.path(), config);
  PolicyModel model = build_policy_model(config, ModelKind::SensVLA, torch::kCPU, "", bev_dir);

  ModelInput input(uint64_t seed) {
    auto in = batch_input(model->vlm->config, 2, 10, seed);
    auto a = torch::rand({3000, 1}) * 6.283;
    auto pts = torch::cat({20 * torch::cos(a), 10 * torch::sin(a), torch::rand({3000, 1}), torch::rand({3000, 1}),
                           0.4 * torch::rand({3000, 1})},
                          1);
    in.points = pts;
    in.point_batch = (torch::arange(3000) % 2).to(torch::kInt64);
    return in;
  }
};

TEST_F(TinySensVla, HasTheBevPathwayWithAFrozenEncoder) {
  EXPECT_TRUE(model->expert->reads_bev());
  bool tokenizer = false, gate = false;
  for (const auto& [name, p] : model->policy_parameters()) {
    EXPECT_NE(name.rfind("bev_encoder.", 0), 0u) << name;
    tokenizer |= name.rfind("bev_tokenizer.", 0) == 0;
    gate |= name == "expert.layers.2.gate";
  }
  EXPECT_TRUE(tokenizer);
  EXPECT_TRUE(gate);
  for (const auto& p : model->bev_encoder->parameters()) EXPECT_FALSE(p.requires_grad());
  model->train();
  EXPECT_TRUE(model->bev_encoder->frozen());
}

TEST_F(TinySensVla, NoBevMakesTheCloudIrrelevantWhileFullUsesIt) {
  model->eval();
  torch::NoGradGuard ng;
  // Open the gate so the pure-BEV layer matters too.
  model->expert->layers->ptr(2)->as<ExpertLayerImpl>()->gate.fill_(1.0);
  auto in = input(1), other = input(1);
  other.points = other.points.flip(0) * 0.5;
  auto noise = torch::randn({2, 10, 6});
  EXPECT_FALSE(torch::allclose(model->sample(in, noise), model->sample(other, noise)));
  apply_ablation(in, parse_ablation("no-bev"), model->vlm->config);
  apply_ablation(other, parse_ablation("no-bev"), model->vlm->config);
  EXPECT_TRUE(torch::allclose(model->sample(in, noise), model->sample(other, noise), 0, 1e-6));
}

TEST_F(TinySensVla, TrainsThroughTheBevTokensAndRoundTrips) {
  model->train();
  auto in = input(2);
  in.bev_keep = torch::ones({2, config.bev.tokens}, torch::kBool);
  in.bev_keep[0][0] = false;
  model->loss(in, torch::randn({2, 10, 6})).backward();
  auto& proj = model->bev_tokenizer->proj->weight;
  ASSERT_TRUE(proj.grad().defined());
  EXPECT_GT(proj.grad().abs().sum().item<double>(), 0.0);
  std::string dir = tmp.path() + "/ckpt";
  save_policy_checkpoint(model, testing::tiny_stats(), dir);
  auto state = read_policy_state(dir);
  EXPECT_EQ(state.kind, ModelKind::SensVLA);
  EXPECT_EQ(std::filesystem::canonical(state.bev_encoder_dir), std::filesystem::canonical(bev_dir));
  auto loaded = load_policy_model(state, torch::kCPU);
  model->eval();
  loaded->eval();
  torch::NoGradGuard ng;
  auto noise = torch::randn({2, 10, 6});
  EXPECT_TRUE(torch::allclose(model->sample(in, noise), loaded->sample(in, noise), 0, 1e-6));
}

TEST_F(TinySensVla, RejectsAnEncoderOfAnotherGrid) {
  auto other = config;
  other.lidar.x_max += 12.8;
  auto e = error_of([&] { build_policy_model(other, ModelKind::SensVLA, torch::kCPU, "", bev_dir); });
  EXPECT_NE(e.find("section 'lidar' differs"), std::string::npos) << e;
  e = error_of([&] { build_policy_model(config, ModelKind::SensVLA, torch::kCPU); });
  EXPECT_NE(e.find("no BEV encoder"), std::string::npos) << e;
}

}  // namespace
}  // namespace sensvla::policy
