// `sensvla train` as a user runs it: a run killed with SIGKILL mid-epoch and
// resumed with --resume ends bit-identical to an uninterrupted run (weights
// and every logged loss); and scripts/train-ddp.sh with two Gloo ranks on
// loopback matches one process on the same global batch (gradients of a
// step, weights after several).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "loopback_port.h"
#include "killed_run.h"
#include "test_util.h"
#include "train_test_util.h"

namespace sensvla {
namespace {

namespace fs = std::filesystem;
using sensvla::testing::run;
using train::testing::free_port;
using train::testing::relative_difference;
using train::testing::tensors_of;

class TrainCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new sensvla::testing::TempDir();
    data_ = root_->path() + "/data";
    vlm_ = train::testing::write_train_fixtures(root_->path());
  }
  static void TearDownTestSuite() { delete root_; }

  // The arguments after `sensvla train`, for the baseline on the fixtures.
  static std::vector<std::string> args(const std::string& run_dir, int batch, int64_t max_steps) {
    return {"--config", sensvla::testing::source_path("configs/tiny.toml"),
            "--set", "vlm.checkpoint=\"" + vlm_ + "\"",
            "--set", "vlm.lora_dropout=0",
            "--set", "expert.dropout=0",
            "--set", "train.batch_size=" + std::to_string(batch),
            "--set", "train.epochs=2",
            "--data", data_, "--split", root_->path() + "/split.json", "--out", run_dir,
            "--model", "baseline", "--max-steps", std::to_string(max_steps),
            "--val-batches", "1", "--workers", "1", "--threads", "1",
            "--image-width", "64", "--image-height", "48", "--quiet"};
  }
  static std::string command_line(const std::vector<std::string>& a) {
    std::string out;
    for (const auto& s : a) out += " '" + s + "'";
    return out;
  }

  // Every logged figure of metrics.jsonl, in order (training and, unless
  // `training_only`, validation lines).
  static std::vector<double> logged(const std::string& run_dir, bool training_only = false) {
    std::vector<double> out;
    std::ifstream in(run_dir + "/metrics.jsonl");
    for (std::string line; std::getline(in, line);) {
      auto j = nlohmann::json::parse(line);
      if (training_only && !j.contains("loss")) continue;
      out.push_back(j["step"].get<double>());
      out.push_back(j.contains("loss") ? j["loss"].get<double>() : j["val_flow_loss"].get<double>());
    }
    return out;
  }
  static sensvla::testing::TempDir* root_;
  static std::string data_, vlm_;
};
sensvla::testing::TempDir* TrainCliTest::root_ = nullptr;
std::string TrainCliTest::data_, TrainCliTest::vlm_;

TEST_F(TrainCliTest, RunKilledMidEpochAndResumedEqualsUninterruptedRun) {
  const std::string full = root_->path() + "/full", killed = root_->path() + "/killed";
  auto full_args = args(full, 4, 10);
  full_args.insert(full_args.end(), {"--val-every", "2"});
  auto r = run(sensvla::testing::sensvla_binary() + " train" + command_line(full_args));
  ASSERT_EQ(r.exit_code, 0) << r.err;

  // Same run, killed with SIGKILL once last/ holds step 4 (mid-epoch: 7 steps
  // per epoch), then resumed from last/.
  auto killed_args = args(killed, 4, 10);
  killed_args.insert(killed_args.end(), {"--val-every", "2"});
  ASSERT_TRUE(sensvla::testing::run_killed_at_step(sensvla::testing::sensvla_binary() + " train" + command_line(killed_args),
                                                   killed + "/last/state.json", "/trainer/step", 4))
      << "the run finished before it could be killed";
  auto state = nlohmann::json::parse(sensvla::testing::read_bytes(killed + "/last/state.json"));
  const int64_t reached = state["trainer"]["step"].get<int64_t>();
  ASSERT_GE(reached, 4);
  ASSERT_LT(reached, 10) << "killed after the last step";

  auto resume_args = args(killed, 4, 10);
  resume_args.insert(resume_args.end(), {"--val-every", "2", "--resume"});
  r = run(sensvla::testing::sensvla_binary() + " train" + command_line(resume_args));
  ASSERT_EQ(r.exit_code, 0) << r.err;

  auto a = tensors_of(full + "/last/weights.safetensors"), b = tensors_of(killed + "/last/weights.safetensors");
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, t] : a) EXPECT_TRUE(torch::equal(t, b.at(name))) << name;
  EXPECT_EQ(logged(full), logged(killed));
  auto oa = tensors_of(full + "/last/optimizer.safetensors"), ob = tensors_of(killed + "/last/optimizer.safetensors");
  for (const auto& [name, t] : oa) EXPECT_TRUE(torch::equal(t, ob.at(name))) << name;
}

TEST_F(TrainCliTest, TwoGlooRanksEqualOneProcessOnTheSameGlobalBatch) {
  const std::string one = root_->path() + "/one-rank", two = root_->path() + "/two-ranks";
  auto one_args = args(one, 8, 3);
  one_args.insert(one_args.end(), {"--dump-gradients", "1"});
  auto r = run(sensvla::testing::sensvla_binary() + " train" + command_line(one_args));
  ASSERT_EQ(r.exit_code, 0) << r.err;

  auto two_args = args(two, 4, 3);  // 4 per rank: the same 8 samples per step
  two_args.insert(two_args.end(), {"--dump-gradients", "1"});
  r = run("MASTER_PORT=" + std::to_string(free_port()) + " SENSVLA_BIN='" + sensvla::testing::sensvla_binary() +
          "' bash '" + sensvla::testing::source_path("scripts/train-ddp.sh") + "' 2" + command_line(two_args));
  ASSERT_EQ(r.exit_code, 0) << r.err;

  auto g1 = tensors_of(one + "/gradients-step-1.safetensors"), g2 = tensors_of(two + "/gradients-step-1.safetensors");
  ASSERT_FALSE(g1.empty());
  ASSERT_EQ(g1.size(), g2.size());
  EXPECT_LT(relative_difference(g1, g2), 1e-5);
  EXPECT_LT(relative_difference(tensors_of(one + "/last/weights.safetensors"), tensors_of(two + "/last/weights.safetensors")),
            1e-4);
  // Training losses (the ranks' mean); validation batches are train.batch_size
  // samples, so they hold other samples in the two runs.
  auto l1 = logged(one, true), l2 = logged(two, true);
  ASSERT_EQ(l1.size(), 6u);
  ASSERT_EQ(l1.size(), l2.size());
  for (size_t i = 0; i < l1.size(); ++i) EXPECT_NEAR(l1[i], l2[i], 1e-4 * std::max(1.0, std::abs(l1[i]))) << i;
}

TEST_F(TrainCliTest, DdpScriptRefusesBadRankCountsAndReportsAFailingRank) {
  auto r = run("bash '" + sensvla::testing::source_path("scripts/train-ddp.sh") + "' zero");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("N must be a positive integer"), std::string::npos) << r.err;
  // Both ranks fail on a missing data directory; the script passes the status on.
  auto a = args(root_->path() + "/never", 4, 1);
  for (auto& s : a)
    if (s == data_) s = root_->path() + "/no-such-data";
  r = run("MASTER_PORT=" + std::to_string(free_port()) + " SENSVLA_BIN='" + sensvla::testing::sensvla_binary() +
          "' bash '" + sensvla::testing::source_path("scripts/train-ddp.sh") + "' 2" + command_line(a));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("no-such-data"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace sensvla
