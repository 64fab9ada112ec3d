// `sensvla pretrain-vision` as a user runs it on a small labelled dataset:
// the label loss falls, OUT is a Qwen3-VL directory that loads strictly
// (vlm::load_qwen3vl) with changed visual.* and every other tensor as in
// VLM_DIR, metrics.json is the JSON printed, a finished run leaves no
// training state, and bad input exits 2 with one line.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/safetensors.h"
#include "killed_run.h"
#include "test_util.h"
#include "vlm/model.h"

namespace sensvla::vlm {
namespace {

namespace fs = std::filesystem;
using sensvla::testing::run;
using sensvla::testing::sensvla_binary;

class PretrainVisionCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new sensvla::testing::TempDir();
    auto r = run(sensvla_binary() + " simulate --out " + dir_->file("data") +
                 " --sequences 3 --seed 5 --scenario loading --duration 4 --no-faults --camera-labels --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    r = run(sensvla_binary() + " vlm make-random --preset tiny --out " + dir_->file("vlm"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::ofstream(dir_->file("split.json"))
        << R"({"train":["seq_00000_loading","seq_00001_loading"],"val":["seq_00002_loading"],"test":[]})";
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string args(const std::string& out) {
    return sensvla_binary() + " pretrain-vision --data " + dir_->file("data") + " --vlm " + dir_->file("vlm") +
           " --split " + dir_->file("split.json") + " --out " + out + " --batch 4 --max-pixels 50176 --threads 1 --json";
  }
  static sensvla::testing::TempDir* dir_;
};
sensvla::testing::TempDir* PretrainVisionCli::dir_ = nullptr;

TEST_F(PretrainVisionCli, LossFallsAndTheOutputLoadsAsQwen3VL) {
  const std::string out = dir_->file("vlm2");
  const auto r = run(args(out) + " --steps 40");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto s = nlohmann::json::parse(r.out);
  EXPECT_LT(s["loss"]["last"].get<double>(), 0.85 * s["loss"]["first"].get<double>()) << s["loss"].dump();
  EXPECT_GT(s["frames"]["train"].get<int>(), 20);
  EXPECT_GT(s["frames"]["val"].get<int>(), 5);
  EXPECT_TRUE(s["val"]["mean_iou"].is_number());
  EXPECT_TRUE(s["val"]["depth_mae_m"].is_number());
  std::ifstream metrics(out + "/metrics.json");
  EXPECT_EQ(nlohmann::json::parse(metrics), s);
  LoadedQwen3VL loaded = load_qwen3vl(out, Qwen3VLOptions{});
  EXPECT_TRUE(loaded.report.unused.empty());
  const Checkpoint a = Checkpoint::open(dir_->file("vlm")), b = Checkpoint::open(out);
  ASSERT_EQ(a.names(), b.names());
  int changed = 0;
  for (const auto& n : a.names()) {
    const bool same = torch::equal(a.tensor(n), b.tensor(n));
    if (n.rfind("model.visual.", 0) == 0) changed += !same;
    else EXPECT_TRUE(same) << n;
  }
  EXPECT_GT(changed, 10);
}

// A finished run removes OUT.checkpoint/, and --resume without one is bad input.
TEST_F(PretrainVisionCli, FinishedRunLeavesNoStateAndResumeNeedsOne) {
  const std::string out = dir_->file("resumed");
  auto r = run(args(out) + " --steps 12 --checkpoint-every 10");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_FALSE(fs::exists(out + ".checkpoint"));  // a finished run removes it
  r = run(args(out) + " --steps 12 --resume");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--resume: no training state"), std::string::npos) << r.err;
}

// A run SIGKILLed after a checkpoint and resumed with --resume ends where an
// uninterrupted run ends: same loss curve, same validation, same weights.
TEST_F(PretrainVisionCli, KilledRunResumedFromItsStateEqualsAnUninterruptedRun) {
  const std::string full = dir_->file("resume-full"), killed = dir_->file("resume-killed");
  const std::string opts = " --steps 10 --checkpoint-every 2";
  auto r = run(args(full) + opts);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto expected = nlohmann::json::parse(r.out);

  ASSERT_TRUE(sensvla::testing::run_killed_at_step(args(killed) + opts, killed + ".checkpoint/state.json", "/step", 4))
      << "the run ended before it could be killed";
  EXPECT_FALSE(fs::exists(killed)) << "a killed run leaves no output";

  r = run(args(killed) + opts + " --resume");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto resumed = nlohmann::json::parse(r.out);
  EXPECT_GE(resumed["resumed_from"].get<int64_t>(), 4);
  EXPECT_EQ(resumed["loss"], expected["loss"]);
  EXPECT_EQ(resumed["val"], expected["val"]);
  EXPECT_EQ(resumed["val_before"], expected["val_before"]);  // the tower as loaded, not the resumed state
  EXPECT_FALSE(fs::exists(killed + ".checkpoint"));
  const Checkpoint a = Checkpoint::open(full), b = Checkpoint::open(killed);
  ASSERT_EQ(a.names(), b.names());
  for (const auto& n : a.names()) EXPECT_TRUE(torch::equal(a.tensor(n), b.tensor(n))) << n;
}

TEST_F(PretrainVisionCli, BadInputIsOneLineWithExitTwo) {
  const std::string out = dir_->file("bad");
  for (const std::string& extra : {std::string(" --lr abc"), std::string(" --steps 0"),
                                   std::string(" --frame-stride -1")}) {
    const auto r = run(args(out) + extra);
    EXPECT_EQ(r.exit_code, 2) << extra;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  // A dataset without labels names the flag that records them.
  sensvla::testing::TempDir plain;
  ASSERT_EQ(run(sensvla_binary() + " simulate --out " + plain.file("d") + " --sequences 2 --duration 2 --quiet").exit_code, 0);
  const auto r = run(sensvla_binary() + " pretrain-vision --data " + plain.file("d") + " --vlm " + dir_->file("vlm") +
                     " --out " + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--camera-labels"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace sensvla::vlm
