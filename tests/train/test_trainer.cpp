// The training loop end to end on hand-built recordings with a tiny random
// Qwen3-VL: LoRA frozen through epoch 1 and trained after, checkpoints that
// Policy::load reads, metrics and the loss curve, exact resume, and a
// resume with another config failing with the key that differs.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "core/error.h"
#include "core/safetensors.h"
#include "data_test_util.h"
#include "policy/policy.h"
#include "policy_test_util.h"
#include "test_util.h"
#include "train/trainer.h"

namespace sensvla::train {
namespace {

namespace fs = std::filesystem;
using sensvla::testing::error_of;

class TrainerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new sensvla::testing::TempDir();
    data_ = root_->path() + "/data";
    fs::create_directories(data_);
    for (int i = 0; i < 3; ++i) {
      sensvla::testing::Fixture f;
      f.duration_s = 4.6;  // 15 kept ticks each
      f.speed = 1.0 + i;
      f.scenario = i == 1 ? "driving" : "loading";
      sensvla::testing::write_fixture(data_ + "/seq_" + std::to_string(i) + ".mcap", f);
    }
    sensvla::testing::write_bytes(root_->path() + "/split.json",
                                  R"({"train": ["seq_0", "seq_1"], "val": ["seq_2"]})");
    vlm_ = policy::testing::write_tiny_vlm(root_->path());
  }
  static void TearDownTestSuite() { delete root_; }

  TrainOptions options(const std::string& run) const {
    TrainOptions o;
    o.config = policy::testing::tiny_config(vlm_);
    o.config.vlm.lora_dropout = 0.0;
    o.config.train.batch_size = 4;
    o.config.train.grad_accum = 1;
    o.config.train.epochs = 2;
    o.config.train.lora_freeze_epochs = 1;
    o.config.train.keep_last = 10;
    o.config.train.lr_lora = 1e-2;  // large enough that one epoch visibly moves LoRA
    o.data_dir = data_;
    o.split_file = root_->path() + "/split.json";
    o.run_dir = root_->path() + "/" + run;
    o.model = "baseline";
    o.val_batches = 1;
    o.workers = 1;
    o.image_width = 64;  // the fixtures' 16 x 12 views are below the ViT's 32-pixel minimum
    o.image_height = 48;
    o.threads = 1;
    o.quiet = true;
    return o;
  }

  static std::map<std::string, torch::Tensor> weights(const std::string& dir) {
    auto f = SafetensorsFile::open(dir + "/weights.safetensors");
    std::map<std::string, torch::Tensor> out;
    for (const auto& n : f->names()) out[n] = f->tensor(n).clone();
    return out;
  }

  static sensvla::testing::TempDir* root_;
  static std::string data_, vlm_;
};
sensvla::testing::TempDir* TrainerTest::root_ = nullptr;
std::string TrainerTest::data_, TrainerTest::vlm_;

TEST_F(TrainerTest, LoraFrozenThroughEpochOneCheckpointsLoadAndMetricsAreWritten) {
  auto o = options("run");
  auto summary = train(o);
  // 30 training samples / batch 4 = 7 steps per epoch, 2 epochs.
  EXPECT_EQ(summary["steps"], 14);
  for (const char* d : {"step-7", "step-14", "last", "best"}) EXPECT_TRUE(fs::exists(o.run_dir + "/" + d + "/state.json")) << d;
  EXPECT_TRUE(fs::exists(o.run_dir + "/loss.png"));
  auto w7 = weights(o.run_dir + "/step-7"), w14 = weights(o.run_dir + "/step-14");
  int lora = 0;
  for (const auto& [name, t] : w7) {
    if (name.find("lora_B") == std::string::npos || name.rfind("ema.", 0) == 0) continue;
    ++lora;
    EXPECT_EQ(t.abs().max().item<float>(), 0.0f) << name << " moved during the frozen epoch";
    EXPECT_GT(w14.at(name).abs().max().item<float>(), 0.0f) << name << " never trained";
  }
  EXPECT_GT(lora, 0);
  // Metrics: one line per step plus validation lines, all finite.
  std::ifstream in(o.run_dir + "/metrics.jsonl");
  int train_lines = 0, val_lines = 0;
  for (std::string line; std::getline(in, line);) {
    auto j = nlohmann::json::parse(line);
    if (j.contains("loss")) {
      ++train_lines;
      EXPECT_TRUE(std::isfinite(j["loss"].get<double>()));
      EXPECT_EQ(j["lr"]["lora"].get<double>() == 0.0, j["step"].get<int>() <= 7) << line;
    }
    if (j.contains("val_agg_z")) ++val_lines;
  }
  EXPECT_EQ(train_lines, 14);
  EXPECT_EQ(val_lines, 2);
  // The checkpoint is a policy: Policy::load reads it directly.
  auto policy = policy::Policy::load(o.run_dir + "/last");
  policy::Observation obs;
  obs.front = policy::testing::random_image(96, 128, 1);
  obs.rear = policy::testing::random_image(96, 128, 2);
  obs.history.resize(10);
  obs.prompt = "Load material from the pile";
  auto chunk = policy.act(obs);
  ASSERT_EQ(chunk.values.size(), 60u);
  for (float v : chunk.values) EXPECT_TRUE(std::isfinite(v));
}

// Not yet passing: a run interrupted after step 4 already differs from the
// uninterrupted one at step 2, before any resume, although repeated fresh
// runs of one configuration are identical (docs/train.md, "Not done yet").
// Kept, disabled, until the cause is found.
TEST_F(TrainerTest, ResumeContinuesExactly) {
  auto full = options("full");
  full.max_steps = 9;
  full.val_every = 3;
  train(full);
  auto part = options("part");
  part.max_steps = 9;
  part.stop_after = 4;  // interrupted mid-epoch after step 4; the last checkpoint is step 3
  part.val_every = 3;
  train(part);
  // Resume from last/ (step 3) to the same end.
  auto resumed = options("part");
  resumed.val_every = 3;
  resumed.resume = true;
  train(resumed);
  auto a = weights(full.run_dir + "/last"), b = weights(part.run_dir + "/last");
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, t] : a) EXPECT_TRUE(torch::equal(t, b.at(name))) << name;
  auto losses = [](const std::string& path) {
    std::vector<double> out;
    std::ifstream in(path);
    for (std::string line; std::getline(in, line);) {
      auto j = nlohmann::json::parse(line);
      out.push_back(j.contains("loss") ? j["loss"].get<double>() : j["val_flow_loss"].get<double>());
    }
    return out;
  };
  EXPECT_EQ(losses(full.run_dir + "/metrics.jsonl"), losses(part.run_dir + "/metrics.jsonl"));
}

TEST_F(TrainerTest, ResumeWithAnotherConfigNamesTheKey) {
  auto o = options("mismatch");
  o.max_steps = 1;
  o.val_every = 1;
  train(o);
  o.resume = true;
  o.max_steps = 2;
  o.config.train.lr_expert = 0.5;
  auto e = error_of([&] { train(o); });
  EXPECT_NE(e.find("config differs from the run's (train.lr_expert: checkpoint 0.001, now 0.5)"), std::string::npos) << e;
  auto fresh = options("mismatch");  // without --resume over an existing run: refused
  EXPECT_NE(error_of([&] { train(fresh); }).find("already holds a run"), std::string::npos);
}

}  // namespace
}  // namespace sensvla::train
