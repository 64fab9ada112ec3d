// `sensvla pretrain-bev` as a user runs it on a small simulated dataset: the
// JSON document and metrics.json agree, the encoder directory loads through
// lidar::load_encoder (what policy::build_policy_model's bev_dir uses) with
// the reported weights hash, a rerun replaces the output, and bad input is
// a one-line error with exit status 2 that leaves no --out behind.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "data/data_test_util.h"
#include "lidar/encoder_io.h"
#include "killed_run.h"
#include "test_util.h"

namespace sensvla::lidar {
namespace {

namespace fs = std::filesystem;
using sensvla::testing::run;
using sensvla::testing::sensvla_binary;
using sensvla::testing::source_path;

class PretrainBevCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new sensvla::testing::TempDir();
    const auto r = run(sensvla_binary() + " simulate --out " + data_dir() +
                       " --sequences 3 --seed 5 --preset demo --scenario mixed --duration 7 --no-faults --jobs 2 --quiet");
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string data_dir() { return dir_->file("data"); }
  static std::string command(const std::string& out, const std::string& extra) {
    return sensvla_binary() + " pretrain-bev --data " + data_dir() + " --out " + out + " --config " +
           source_path("configs/tiny.toml") + " " + extra;
  }
  static sensvla::testing::TempDir* dir_;
};
sensvla::testing::TempDir* PretrainBevCli::dir_ = nullptr;

TEST_F(PretrainBevCli, WritesALoadableEncoderAndMetrics) {
  const std::string out = dir_->file("enc");
  auto r = run(command(out, "--steps 4 --batch 2 --val-samples 6 --json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);  // exactly one document
  EXPECT_EQ(j["steps"], 4);
  EXPECT_EQ(j["batch"], 2);
  EXPECT_EQ(j["config"], "tiny");
  EXPECT_EQ(j["bev_shape"], nlohmann::json({96, 32, 64}));
  EXPECT_EQ(j["samples"]["val_evaluated"], 6);
  EXPECT_GT(j["samples"]["train"].get<int64_t>(), 0);
  for (const char* c : {"pile", "wall", "dump_target", "rock"}) EXPECT_TRUE(j["val"]["iou"].contains(c)) << c;
  EXPECT_TRUE(j["val"]["occupancy_iou"].is_number());
  EXPECT_TRUE(j["val"]["height_mae_m"].is_number());
  EXPECT_GT(j["samples_per_s"].get<double>(), 0);
  EXPECT_GT(j["seconds"]["total"].get<double>(), 0);
  EXPECT_FALSE(j["loss"]["curve"].empty());

  const auto on_disk = nlohmann::json::parse(sensvla::testing::read_bytes(out + "/metrics.json"));
  EXPECT_EQ(on_disk, j);
  EXPECT_TRUE(fs::exists(out + "/bev_head.safetensors"));
  const LoadedEncoder loaded = load_encoder(out);
  EXPECT_TRUE(loaded.encoder->frozen());
  EXPECT_EQ(loaded.weights_hash, j["encoder_weights_hash"]);
  EXPECT_EQ(loaded.config.name, "tiny");
  EXPECT_TRUE(loaded.report.unused.empty());
  for (const auto& e : fs::directory_iterator(dir_->path()))
    EXPECT_EQ(e.path().filename().string().find(".staging"), std::string::npos) << e.path();

  // A rerun over the same --out replaces it; the human summary names the figures.
  r = run(command(out, "--steps 2 --batch 2 --val-samples 4 --seed 1 --quiet"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("occupancy IoU"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("after 2 steps of 2"), std::string::npos) << r.out;
  EXPECT_EQ(nlohmann::json::parse(sensvla::testing::read_bytes(out + "/metrics.json"))["steps"], 2);
  EXPECT_NE(load_encoder(out).weights_hash, loaded.weights_hash);
}

TEST_F(PretrainBevCli, KilledRunResumedFromItsCheckpointEqualsAnUninterruptedRun) {
  const std::string full = dir_->file("resume-full"), killed = dir_->file("resume-killed");
  const std::string opts = "--steps 8 --batch 2 --val-samples 4 --checkpoint-every 2 --workers 1 --threads 1 --json";
  auto r = run(command(full, opts));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto expected = nlohmann::json::parse(r.out);
  EXPECT_FALSE(fs::exists(full + ".checkpoint")) << "a finished run keeps no checkpoint";

  // The same run, SIGKILLed once its step-4 checkpoint exists.
  ASSERT_TRUE(sensvla::testing::run_killed_at_step(command(killed, opts), killed + ".checkpoint/state.json", "/step", 4,
                                                   std::chrono::seconds(180)))
      << "the run ended before it could be killed";
  EXPECT_FALSE(fs::exists(killed)) << "a killed run leaves no output";

  r = run(command(killed, opts + " --resume"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto resumed = nlohmann::json::parse(r.out);
  EXPECT_GE(resumed["resumed_at_step"].get<int64_t>(), 4);
  EXPECT_EQ(resumed["encoder_weights_hash"], expected["encoder_weights_hash"]);
  EXPECT_EQ(resumed["loss"], expected["loss"]);
  EXPECT_EQ(resumed["val"], expected["val"]);
  EXPECT_FALSE(fs::exists(killed + ".checkpoint"));

  // --resume without a checkpoint, or with other options, is refused.
  r = run(command(dir_->file("resume-none"), opts + " --resume"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no pretrain-bev checkpoint to resume from"), std::string::npos) << r.err;
}

// One line on stderr, exit status 2, nothing at --out (--quiet: no index progress lines).
void expect_bad_input(const std::string& cmd, const std::string& out, const std::string& message) {
  const auto r = run(cmd + " --quiet");
  EXPECT_EQ(r.exit_code, 2) << cmd << "\n" << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(message), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_FALSE(fs::exists(out)) << out;
}

TEST_F(PretrainBevCli, BadInputIsOneLineAndLeavesNoOutput) {
  const std::string out = dir_->file("never");
  expect_bad_input(command(out, "--steps 0"), out, "--steps: expected a positive count, got 0");
  expect_bad_input(command(out, "--steps abc"), out, "--steps");
  expect_bad_input(command(out, "--batch -1"), out, "--batch: expected a positive count");
  expect_bad_input(command(out, "--lr 0"), out, "--lr: expected a positive learning rate");
  expect_bad_input(sensvla_binary() + " pretrain-bev --data " + dir_->file("missing") + " --out " + out, out,
                   "missing: not a directory");
  // Recordings without /ground_truth/bev (hand-built, not simulated).
  const std::string plain = dir_->file("plain");
  fs::create_directories(plain);
  sensvla::testing::Fixture f;
  sensvla::testing::write_fixture(plain + "/seq_0.mcap", f);
  expect_bad_input(sensvla_binary() + " pretrain-bev --data " + plain + " --out " + out + " --config " +
                       source_path("configs/tiny.toml"),
                   out, "no recording has /ground_truth/bev");
  // --out that is something else is refused before any work.
  const std::string taken = dir_->file("taken");
  fs::create_directories(taken);
  sensvla::testing::write_bytes(taken + "/notes.txt", "mine");
  const auto r = run(command(taken, "--steps 1"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("is not a pretrain-bev output"), std::string::npos) << r.err;
  EXPECT_EQ(sensvla::testing::read_bytes(taken + "/notes.txt"), "mine");
}

}  // namespace
}  // namespace sensvla::lidar
