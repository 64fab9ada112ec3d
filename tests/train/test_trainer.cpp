// The training loop end to end on hand-built recordings with a tiny random
// Qwen3-VL: LoRA frozen for its share of the schedule and trained after,
// checkpoints that Policy::load reads, metrics and the loss curve, exact
// resume, --save-every checkpoints without validation that a resume
// continues from, and a resume with another config failing with the key
// that differs.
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
#include "train_test_util.h"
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
    vlm_ = testing::write_train_fixtures(root_->path());
  }
  static void TearDownTestSuite() { delete root_; }

  TrainOptions options(const std::string& run) const {
    TrainOptions o;
    o.config = policy::testing::tiny_config(vlm_);
    o.config.vlm.lora_dropout = 0.0;
    o.config.train.batch_size = 4;
    o.config.train.grad_accum = 1;
    o.config.train.epochs = 2;
    o.config.train.lora_freeze_share = 0.5;  // of 2 epochs: the first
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
    return testing::tensors_of(dir + "/weights.safetensors");
  }

  static sensvla::testing::TempDir* root_;
  static std::string data_, vlm_;
};
sensvla::testing::TempDir* TrainerTest::root_ = nullptr;
std::string TrainerTest::data_, TrainerTest::vlm_;

TEST_F(TrainerTest, LoraFrozenForItsShareCheckpointsLoadAndMetricsAreWritten) {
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
      EXPECT_EQ(j["lora"].get<bool>(), j["step"].get<int>() > 7) << line;
    }
    if (j.contains("val_agg_z")) ++val_lines;
  }
  EXPECT_EQ(train_lines, 14);
  EXPECT_EQ(val_lines, 2);
  EXPECT_EQ(summary["lora"], (nlohmann::json{{"frozen_steps", 7}, {"trained_steps", 7}, {"first_trained_step", 8},
                                             {"total_steps", 14}}));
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

// The freeze follows the schedule, not the epoch: a share of 0.3 of a
// 5-step run freezes round(1.5) = 2 steps. --save-every 2 writes step-2 and
// last/ without a validation line; a run killed after step 3 resumes from
// step 2 and ends where an uninterrupted run ends.
TEST_F(TrainerTest, SaveEveryWritesLastWithoutValidatingAndResumeContinues) {
  auto o = options("save-every");
  o.config.train.lora_freeze_share = 0.3;
  o.max_steps = 5;
  o.save_every = 2;
  o.stop_after = 3;
  train(o);
  ASSERT_TRUE(fs::exists(o.run_dir + "/last/state.json"));
  EXPECT_TRUE(fs::exists(o.run_dir + "/step-2/state.json"));
  EXPECT_FALSE(fs::exists(o.run_dir + "/best"));  // nothing validated yet
  auto state = nlohmann::json::parse(sensvla::testing::read_bytes(o.run_dir + "/last/state.json"));
  EXPECT_EQ(state["trainer"]["step"], 2);
  EXPECT_EQ(state["trainer"]["lora"]["frozen_steps"], 2);
  auto resumed = options("save-every");
  resumed.config.train.lora_freeze_share = 0.3;
  resumed.save_every = 2;
  resumed.resume = true;
  const auto summary = train(resumed);
  EXPECT_EQ(summary["steps"], 5);
  EXPECT_EQ(summary["lora"]["first_trained_step"], 3);
  EXPECT_TRUE(fs::exists(o.run_dir + "/step-4/state.json"));
  EXPECT_TRUE(fs::exists(o.run_dir + "/best/state.json"));  // the last step validates
  std::ifstream in(o.run_dir + "/metrics.jsonl");
  std::vector<int> steps, val_steps;
  for (std::string line; std::getline(in, line);) {
    auto j = nlohmann::json::parse(line);
    if (j.contains("loss")) {
      steps.push_back(j["step"].get<int>());
      EXPECT_EQ(j["lora"].get<bool>(), j["step"].get<int>() > 2) << line;
    }
    if (j.contains("val_agg_z")) val_steps.push_back(j["step"].get<int>());
  }
  EXPECT_EQ(steps, (std::vector<int>{1, 2, 3, 4, 5}));  // step 3 of the killed run replaced, not repeated
  EXPECT_EQ(val_steps, (std::vector<int>{5}));
  // A negative count is refused by the CLI; the library rejects it too.
  auto bad = options("save-every-bad");
  bad.save_every = -1;
  EXPECT_NE(error_of([&] { train(bad); }).find("--save-every"), std::string::npos);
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

using testing::relative_difference;
using testing::tensors_of;

TEST_F(TrainerTest, AccumulatingTwoBatchesOfFourEqualsOneBatchOfEight) {
  // SPEC §6's accumulation, scaled down: 2 x 4 accumulated against one batch of 8.
  auto big = options("accum-1x8");
  big.config.train.batch_size = 8;
  big.config.train.grad_accum = 1;
  big.max_steps = 2;
  big.dump_gradients_step = 2;
  auto small = options("accum-2x4");
  small.config.train.batch_size = 4;
  small.config.train.grad_accum = 2;
  small.max_steps = 2;
  small.dump_gradients_step = 2;
  train(big);
  train(small);
  auto g8 = tensors_of(big.run_dir + "/gradients-step-2.safetensors");
  auto g4 = tensors_of(small.run_dir + "/gradients-step-2.safetensors");
  ASSERT_EQ(g8.size(), g4.size());
  ASSERT_FALSE(g8.empty());
  EXPECT_LT(relative_difference(g8, g4), 1e-5);
  // Not trivially equal: one batch of 4 alone has other gradients.
  auto one = options("accum-1x4");
  one.config.train.batch_size = 4;
  one.max_steps = 2;
  one.dump_gradients_step = 2;
  train(one);
  EXPECT_GT(relative_difference(g8, tensors_of(one.run_dir + "/gradients-step-2.safetensors")), 1e-3);
}

TEST_F(TrainerTest, EncoderCacheGivesTheSameRunAndIsReadBack) {
  // sensvla: both frozen encoders (ViT and PointPillars) are cached.
  auto cached = options("cache-on");
  cached.model = "sensvla";
  cached.bev_encoder_dir = policy::testing::write_tiny_bev(root_->path() + "/cache-bev", cached.config);
  cached.max_steps = 9;  // into the second epoch, where every training sample is a hit
  auto plain = cached;
  plain.run_dir = root_->path() + "/cache-off";
  plain.cache_encoders = false;
  auto s_cached = train(cached);
  auto s_plain = train(plain);
  EXPECT_TRUE(s_plain["encoder_cache"].is_null());
  const auto& c = s_cached["encoder_cache"];
  // Misses, for each of the two encoders: the 28 training samples of epoch 1
  // (7 batches of 4 out of 30), the 4 validation samples once, and at most
  // the 2 samples epoch 1 left out; everything after is a hit.
  EXPECT_GE(c["misses"].get<int64_t>(), 2 * (28 + 4)) << c.dump();
  EXPECT_LE(c["misses"].get<int64_t>(), 2 * (30 + 4)) << c.dump();
  EXPECT_GT(c["hits"].get<int64_t>(), 0);
  EXPECT_GT(c["bytes"].get<int64_t>(), 0);
  EXPECT_TRUE(fs::exists(cached.run_dir + "/cache/bev"));
  EXPECT_TRUE(fs::exists(cached.run_dir + "/cache/vision"));
  EXPECT_LT(relative_difference(weights(plain.run_dir + "/last"), weights(cached.run_dir + "/last")), 1e-4);
  EXPECT_NEAR(s_cached["final_loss"].get<double>(), s_plain["final_loss"].get<double>(),
              1e-4 * std::abs(s_plain["final_loss"].get<double>()));
}

TEST_F(TrainerTest, Bf16AutocastKeepsFloatMasterWeightsAndTracksFloatTraining) {
  auto fp32 = options("fp32");
  fp32.max_steps = 4;
  auto bf16 = fp32;
  bf16.run_dir = root_->path() + "/bf16";
  bf16.config.train.bf16 = true;
  auto a = train(fp32), b = train(bf16);
  EXPECT_EQ(b["autocast"], "bf16");
  auto w32 = weights(fp32.run_dir + "/last"), w16 = weights(bf16.run_dir + "/last");
  for (const auto& [name, t] : w16) EXPECT_EQ(t.scalar_type(), torch::kFloat32) << name;
  const double la = a["final_loss"].get<double>(), lb = b["final_loss"].get<double>();
  EXPECT_TRUE(std::isfinite(lb));
  EXPECT_NE(la, lb) << "autocast changed nothing";
  EXPECT_NEAR(la, lb, 0.05 * la);
  const double d = relative_difference(w32, w16);
  EXPECT_GT(d, 0.0);
  EXPECT_LT(d, 0.05);
}

}  // namespace
}  // namespace sensvla::train
