// Trainer building blocks: schedule values, AdamW against
// torch::optim::AdamW, optimizer/EMA state round trips, EMA math, atomic
// checkpoint directories and the resumable metrics log.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "core/error.h"
#include "test_util.h"
#include "train/adamw.h"
#include "train/checkpoint_dir.h"
#include "train/ema.h"
#include "train/lr_schedule.h"
#include "train/metrics_log.h"

namespace sensvla::train {
namespace {

namespace fs = std::filesystem;
using sensvla::testing::error_of;
using sensvla::testing::TempDir;

TEST(LrSchedule, WarmupEndMidCosineAndEnd) {
  LrSchedule s{105, 0.05};  // 5 warm-up steps, 100 cosine steps
  ASSERT_EQ(s.warmup_steps(), 5);
  EXPECT_DOUBLE_EQ(s.factor(0), 0.2);
  EXPECT_DOUBLE_EQ(s.factor(4), 1.0);   // last warm-up step reaches the base rate
  EXPECT_DOUBLE_EQ(s.factor(5), 1.0);   // cosine starts at its top
  EXPECT_NEAR(s.factor(55), 0.5, 1e-12);  // half-way through the decay
  EXPECT_NEAR(s.factor(104), 0.5 * (1 + std::cos(M_PI * 0.99)), 1e-12);
  EXPECT_NEAR(s.factor(105), 0.0, 1e-12);
  for (int64_t i = 5; i < 105; ++i) EXPECT_LE(s.factor(i + 1), s.factor(i));
  EXPECT_DOUBLE_EQ((LrSchedule{10, 0.0}).factor(0), 1.0);  // no warm-up
}

// The paper's 1 epoch of 30 as a share: the same part of any schedule.
TEST(LrSchedule, LoraFreezeIsAShareOfTheSteps) {
  const double paper = 1.0 / 30.0;
  EXPECT_EQ(lora_frozen_steps(paper, 30 * 1000), 1000);  // 30 epochs of 1,000 steps: the first epoch
  EXPECT_EQ(lora_frozen_steps(paper, 4000), 133);         // the full demo: LoRA trains 3,867 of 4,000 steps
  EXPECT_EQ(lora_frozen_steps(paper, 1350), 45);          // the quick demo's 3 epochs
  EXPECT_EQ(lora_frozen_steps(paper, 10), 0);             // too short to freeze a whole step
  EXPECT_EQ(lora_frozen_steps(0.0, 4000), 0);
  EXPECT_EQ(lora_frozen_steps(1.0, 4000), 4000);          // never trains
  EXPECT_EQ(lora_frozen_steps(0.5, 7), 4);                // rounds half away from zero
}

struct Params {
  torch::Tensor a = torch::randn({4, 3}).requires_grad_();
  torch::Tensor b = torch::randn({5}).requires_grad_();
};

std::vector<ParamGroup> groups_of(Params& p, double lr_a, double lr_b) {
  return {{"expert", lr_a, 1e-2, {"a"}, {p.a}}, {"lora", lr_b, 0.0, {"b"}, {p.b}}};
}

void set_grads(Params& p, int step) {
  torch::manual_seed(100 + step);
  p.a.mutable_grad() = torch::randn({4, 3});
  p.b.mutable_grad() = torch::randn({5});
}

TEST(AdamW, MatchesTorchAdamWUpdateForUpdate) {
  torch::manual_seed(1);
  Params mine, ref;
  ref.a = mine.a.detach().clone().requires_grad_();
  ref.b = mine.b.detach().clone().requires_grad_();
  AdamW opt(groups_of(mine, 1e-2, 3e-3));
  std::vector<torch::optim::OptimizerParamGroup> groups;
  groups.emplace_back(std::vector<torch::Tensor>{ref.a},
                      std::make_unique<torch::optim::AdamWOptions>(torch::optim::AdamWOptions(1e-2).weight_decay(1e-2)));
  groups.emplace_back(std::vector<torch::Tensor>{ref.b},
                      std::make_unique<torch::optim::AdamWOptions>(torch::optim::AdamWOptions(3e-3).weight_decay(0.0)));
  torch::optim::AdamW torch_opt(std::move(groups));
  for (int step = 0; step < 20; ++step) {
    set_grads(mine, step);
    set_grads(ref, step);
    opt.step(1.0);
    torch_opt.step();
    ASSERT_TRUE(torch::allclose(mine.a, ref.a, 1e-6, 1e-7)) << step;
    ASSERT_TRUE(torch::allclose(mine.b, ref.b, 1e-6, 1e-7)) << step;
  }
  EXPECT_DOUBLE_EQ(opt.current_lr("lora", 0.5), 1.5e-3);
}

TEST(AdamW, FrozenGroupAndMissingGradientsLeaveParametersAndState) {
  torch::manual_seed(2);
  Params p;
  AdamW opt(groups_of(p, 1e-2, 1e-2));
  opt.set_frozen("lora", true);
  auto b0 = p.b.detach().clone();
  set_grads(p, 0);
  opt.step(1.0);
  EXPECT_TRUE(torch::equal(p.b, b0));  // bit-identical while frozen
  EXPECT_EQ(opt.current_lr("lora", 1.0), 0.0);
  EXPECT_EQ(opt.state_json()["groups"][1]["steps"]["b"], 0);
  opt.set_frozen("lora", false);
  auto a1 = p.a.detach().clone();
  p.a.mutable_grad() = torch::Tensor();  // no gradient: no update of a
  opt.step(1.0);
  EXPECT_TRUE(torch::equal(p.a, a1));
  EXPECT_FALSE(torch::equal(p.b, b0));
  auto state = opt.state_json();
  EXPECT_EQ(state["groups"][0]["steps"]["a"], 1);
  EXPECT_EQ(state["groups"][1]["steps"]["b"], 1);
}

TEST(AdamW, StateRoundTripContinuesBitExactly) {
  torch::manual_seed(3);
  Params p;
  AdamW opt(groups_of(p, 1e-2, 1e-3));
  for (int s = 0; s < 3; ++s) {
    set_grads(p, s);
    opt.step(0.7);
  }
  std::map<std::string, torch::Tensor> saved;
  for (auto& [k, v] : opt.state_tensors()) saved[k] = v.clone();
  auto json = opt.state_json();
  Params q;
  q.a = p.a.detach().clone().requires_grad_();
  q.b = p.b.detach().clone().requires_grad_();
  AdamW resumed(groups_of(q, 1e-2, 1e-3));
  resumed.load_state(saved, json, "ckpt");
  for (int s = 3; s < 6; ++s) {
    set_grads(p, s);
    set_grads(q, s);
    opt.step(0.7);
    resumed.step(0.7);
  }
  EXPECT_TRUE(torch::equal(p.a, q.a));
  EXPECT_TRUE(torch::equal(p.b, q.b));
}

TEST(AdamW, LoadStateNamesTheMismatch) {
  Params p;
  AdamW opt(groups_of(p, 1e-2, 1e-3));
  std::map<std::string, torch::Tensor> saved;
  for (auto& [k, v] : opt.state_tensors()) saved[k] = v.clone();
  auto json = opt.state_json();
  auto bad = saved;
  bad["exp_avg/a"] = torch::zeros({3, 4});
  EXPECT_NE(error_of([&] { opt.load_state(bad, json, "run/last/optimizer.safetensors"); })
                .find("run/last/optimizer.safetensors: tensor 'exp_avg/a' has shape [3, 4], expected [4, 3]"),
            std::string::npos);
  bad = saved;
  bad.erase("exp_avg_sq/b");
  EXPECT_NE(error_of([&] { opt.load_state(bad, json, "x"); }).find("missing tensor 'exp_avg_sq/b'"), std::string::npos);
  auto bad_json = json;
  bad_json["groups"][1]["name"] = "bev_resampler";
  EXPECT_NE(error_of([&] { opt.load_state(saved, bad_json, "x"); }).find("is 'bev_resampler', expected 'lora'"),
            std::string::npos);
}

TEST(Ema, DecayWarmsUpAndAveragesAnalytically) {
  auto w = torch::full({3}, 1.0f);
  Ema ema({"w"}, {w}, 0.999);
  EXPECT_DOUBLE_EQ(ema.current_decay(), 0.1);  // (1 + 0) / (10 + 0)
  w.fill_(2.0f);
  ema.update();  // 0.1 * 1 + 0.9 * 2 = 1.9
  EXPECT_NEAR(ema.state_tensors()[0].second[0].item<float>(), 1.9f, 1e-6);
  EXPECT_DOUBLE_EQ(ema.current_decay(), 2.0 / 11.0);
  w.fill_(0.0f);
  ema.update();  // 2/11 * 1.9
  EXPECT_NEAR(ema.state_tensors()[0].second[0].item<float>(), 1.9 * 2.0 / 11.0, 1e-6);
  for (int i = 0; i < 20000; ++i) ema.update();
  EXPECT_DOUBLE_EQ(ema.current_decay(), 0.999);
}

TEST(Ema, SwapTwiceRestoresAndStateRoundTrips) {
  auto w = torch::tensor({1.0f, 2.0f});
  Ema ema({"w"}, {w}, 0.5);
  w.fill_(3.0f);
  ema.update();
  const float shadow = ema.state_tensors()[0].second[0].item<float>();
  ema.swap();
  EXPECT_EQ(w[0].item<float>(), shadow);
  ema.swap();
  EXPECT_EQ(w[0].item<float>(), 3.0f);
  std::map<std::string, torch::Tensor> saved;
  for (auto& [k, v] : ema.state_tensors()) saved[k] = v.clone();
  Ema other({"w"}, {w}, 0.5);
  other.load_state(saved, ema.updates(), "ckpt");
  EXPECT_TRUE(torch::equal(other.state_tensors()[0].second, ema.state_tensors()[0].second));
  EXPECT_EQ(other.current_decay(), ema.current_decay());
  saved["ema/w"] = torch::zeros({3});
  EXPECT_NE(error_of([&] { other.load_state(saved, 1, "ckpt"); }).find("'ema/w' has shape [3], expected [2]"),
            std::string::npos);
}

void write_text(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

TEST(CheckpointDir, ReplacesWholeDirectoriesAndSurvivesFailures) {
  TempDir run;
  write_checkpoint_dir(run.path(), "last", [](const std::string& d) { write_text(d + "/state.json", "1"); });
  EXPECT_EQ(sensvla::testing::read_bytes(run.path() + "/last/state.json"), "1");
  write_checkpoint_dir(run.path(), "last", [](const std::string& d) { write_text(d + "/state.json", "2"); });
  EXPECT_EQ(sensvla::testing::read_bytes(run.path() + "/last/state.json"), "2");
  // A failing writer leaves the previous checkpoint and no staging directory.
  EXPECT_THROW(write_checkpoint_dir(run.path(), "last",
                                    [](const std::string& d) {
                                      write_text(d + "/state.json", "3");
                                      throw_bad_input("disk full");
                                    }),
               Error);
  EXPECT_EQ(sensvla::testing::read_bytes(run.path() + "/last/state.json"), "2");
  EXPECT_FALSE(fs::exists(run.path() + "/.staging-last"));
  copy_checkpoint_dir(run.path(), "last", "best");
  EXPECT_EQ(sensvla::testing::read_bytes(run.path() + "/best/state.json"), "2");
}

TEST(CheckpointDir, RecoverPutsBackAnInterruptedReplacement) {
  TempDir run;
  fs::create_directories(run.path() + "/.old-last");
  write_text(run.path() + "/.old-last/state.json", "old");
  fs::create_directories(run.path() + "/.staging-best");
  recover_checkpoints(run.path());
  EXPECT_EQ(sensvla::testing::read_bytes(run.path() + "/last/state.json"), "old");
  EXPECT_FALSE(fs::exists(run.path() + "/.staging-best"));
}

TEST(CheckpointDir, PruneKeepsTheNewestSteps) {
  TempDir run;
  for (int s : {100, 20, 300, 4000})
    write_checkpoint_dir(run.path(), "step-" + std::to_string(s), [](const std::string&) {});
  fs::create_directories(run.path() + "/step-abc");  // not a step directory
  EXPECT_EQ(step_checkpoints(run.path()), (std::vector<int64_t>{20, 100, 300, 4000}));
  prune_step_checkpoints(run.path(), 2);
  EXPECT_EQ(step_checkpoints(run.path()), (std::vector<int64_t>{300, 4000}));
  EXPECT_TRUE(fs::exists(run.path() + "/step-abc"));
}

TEST(MetricsLog, ResumeCutsBackToTheCheckpointStep) {
  TempDir run;
  const std::string path = run.path() + "/metrics.jsonl";
  {
    MetricsLog log(path);
    for (int s = 1; s <= 5; ++s) log.append({{"step", s}, {"loss", 1.0 / s}});
  }
  // A torn line, as SIGKILL mid-write can leave.
  std::ofstream(path, std::ios::app) << "{\"step\": 6, \"lo";
  {
    MetricsLog log(path, 3);
    log.append({{"step", 4}, {"loss", 0.25}});
  }
  auto text = sensvla::testing::read_bytes(path);
  std::istringstream in(text);
  std::vector<int> steps;
  for (std::string line; std::getline(in, line);) steps.push_back(nlohmann::json::parse(line)["step"].get<int>());
  EXPECT_EQ(steps, (std::vector<int>{1, 2, 3, 4}));
  EXPECT_THROW(MetricsLog(run.path() + "/no/such/dir/m.jsonl"), Error);
}

}  // namespace
}  // namespace sensvla::train
