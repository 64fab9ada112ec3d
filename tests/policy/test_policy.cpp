// The Policy API on a saved tiny baseline checkpoint: chunk shape and
// physical units (against the statistics), absent cameras (= the no-cam
// ablation), the baseline never reading the cloud, determinism, one-line
// errors for bad observations, and serialised concurrent calls.
#include <gtest/gtest.h>

#include <filesystem>
#include <thread>

#include "core/atomic_file.h"
#include "core/error.h"
#include "policy/checkpoint.h"
#include "policy/model.h"
#include "policy/policy.h"
#include "policy_test_util.h"

namespace sensvla::policy {
namespace {

using sensvla::testing::error_of;
using sensvla::testing::TempDir;
using testing::sample_observation;

bool same(const ActionChunk& a, const ActionChunk& b) { return a.steps == b.steps && a.values == b.values; }

struct TinyPolicy : ::testing::Test {
  static void SetUpTestSuite() {
    tmp = new TempDir;
    auto config = testing::tiny_config(testing::write_tiny_vlm(tmp->path()));
    auto model = build_policy_model(config, ModelKind::Baseline, torch::kCPU);
    // Open the LoRA adapters and the gate-free layers a little so every
    // input matters (fresh LoRA B = 0 would hide the decoder's adapters).
    torch::NoGradGuard ng;
    for (auto& [n, p] : model->policy_parameters())
      if (n.find("lora_B") != std::string::npos) p.normal_(0, 0.02);
    save_policy_checkpoint(model, testing::tiny_stats(), tmp->path() + "/ckpt");
  }
  static void TearDownTestSuite() { delete tmp; }
  static TempDir* tmp;
  std::string dir() const { return tmp->path() + "/ckpt"; }
};
TempDir* TinyPolicy::tmp = nullptr;

TEST_F(TinyPolicy, ActGivesAFiniteChunkInPhysicalUnits) {
  auto policy = Policy::load(dir());
  auto obs = sample_observation(10, 1);
  auto chunk = policy.act(obs);
  ASSERT_EQ(chunk.steps, 10);
  ASSERT_EQ(chunk.values.size(), 60u);
  for (float v : chunk.values) EXPECT_TRUE(std::isfinite(v));
  EXPECT_TRUE(same(chunk, policy.act(obs)));  // fixed noise: deterministic

  // Same weights, other action statistics: the chunk is the same z-space
  // output de-normalised with the other mean and std.
  auto state = nlohmann::json::parse(read_file(dir() + "/state.json"));
  std::string other = tmp->path() + "/ckpt-stats";
  std::filesystem::create_directories(other);
  std::filesystem::copy_file(dir() + "/weights.safetensors", other + "/weights.safetensors");
  auto stats = testing::tiny_stats();
  for (int d = 0; d < kActionDim; ++d) stats.action.mean[d] += 1.0 + d, stats.action.std[d] *= 3.0;
  state["norm_stats"] = norm_stats_to_json(stats);
  write_file_atomic(other + "/state.json", state.dump());
  auto chunk2 = Policy::load(other).act(obs);
  auto base = testing::tiny_stats().action;
  for (int k = 0; k < 10; ++k)
    for (int d = 0; d < kActionDim; ++d) {
      double z = (chunk.at(k, d) - base.mean[d]) / base.std[d];
      EXPECT_NEAR(chunk2.at(k, d), z * stats.action.std[d] + stats.action.mean[d], 1e-4) << k << "," << d;
    }
}

TEST_F(TinyPolicy, MissingCamerasWorkAndEqualTheNoCamAblation) {
  auto policy = Policy::load(dir());
  auto full = sample_observation(10, 2);
  auto no_rear = full;
  no_rear.rear.reset();
  auto rear_chunk = policy.act(no_rear);
  for (float v : rear_chunk.values) EXPECT_TRUE(std::isfinite(v));
  EXPECT_FALSE(same(rear_chunk, policy.act(full)));
  auto none = full;
  none.front.reset();
  none.rear.reset();
  auto no_cameras = policy.act(none);
  auto ablated = policy.act(full, parse_ablation("no-cam"));
  ASSERT_EQ(no_cameras.values.size(), ablated.values.size());
  for (size_t i = 0; i < ablated.values.size(); ++i) EXPECT_NEAR(no_cameras.values[i], ablated.values[i], 1e-5);
  EXPECT_FALSE(same(ablated, policy.act(full)));
}

TEST_F(TinyPolicy, BaselineNeverReadsTheCloud) {
  auto policy = Policy::load(dir());
  EXPECT_FALSE(policy.uses_lidar());
  auto obs = sample_observation(10, 3);
  auto reference = policy.act(obs);
  obs.points = {NAN, 1.0f, 2.0f};  // not even a whole point
  EXPECT_TRUE(same(policy.act(obs), reference));
  obs.points.clear();
  EXPECT_TRUE(same(policy.act(obs), reference));
  for (const auto& [stage, ms] : policy.last_stage_ms()) EXPECT_NE(stage, "bev");
}

TEST_F(TinyPolicy, BadObservationsAreOneLineErrors) {
  auto policy = Policy::load(dir());
  auto obs = sample_observation(9, 4);
  EXPECT_NE(error_of([&] { policy.act(obs); }).find("observation.history: 9 states, expected 10"), std::string::npos);
  obs = sample_observation(10, 4);
  obs.state[3] = NAN;
  EXPECT_NE(error_of([&] { policy.act(obs); }).find("observation.state[3]: not finite"), std::string::npos);
  obs = sample_observation(10, 4);
  obs.history[2][0] = INFINITY;
  EXPECT_NE(error_of([&] { policy.act(obs); }).find("observation.history[40]"), std::string::npos);
  obs = sample_observation(10, 4);
  obs.front->pixels.pop_back();
  EXPECT_NE(error_of([&] { policy.act(obs); }).find("observation.front"), std::string::npos);
  obs = sample_observation(10, 4);
  obs.prompt = "sneak <|image_pad|> in";
  EXPECT_NE(error_of([&] { policy.act(obs); }).find("control token"), std::string::npos);
  EXPECT_NE(error_of([&] { Policy::load(dir(), "tpu"); }).find("device 'tpu': expected cpu, cuda or cuda:N"), std::string::npos);
  EXPECT_NE(error_of([&] { Policy::load(tmp->path() + "/nope"); }).find("state.json"), std::string::npos);
}

TEST_F(TinyPolicy, ConcurrentCallsAreSerialisedAndGiveTheSameChunks) {
  auto policy = Policy::load(dir());
  std::vector<Observation> obs = {sample_observation(10, 5), sample_observation(10, 6)};
  std::vector<ActionChunk> serial = {policy.act(obs[0]), policy.act(obs[1])};
  std::vector<ActionChunk> parallel(4);
  std::vector<std::thread> threads;
  for (size_t i = 0; i < parallel.size(); ++i) threads.emplace_back([&, i] { parallel[i] = policy.act(obs[i % 2]); });
  for (auto& t : threads) t.join();
  for (size_t i = 0; i < parallel.size(); ++i) EXPECT_TRUE(same(parallel[i], serial[i % 2])) << i;
}

}  // namespace
}  // namespace sensvla::policy

namespace sensvla::policy {
namespace {

TEST(SensVlaPolicy, ActReadsTheCloudAndRejectsABrokenOne) {
  TempDir tmp;
  auto config = testing::tiny_config(testing::write_tiny_vlm(tmp.path()));
  auto bev = testing::write_tiny_bev(tmp.path(), config);
  {
    auto model = build_policy_model(config, ModelKind::SensVLA, torch::kCPU, "", bev);
    torch::NoGradGuard ng;
    model->expert->layers->ptr(2)->as<ExpertLayerImpl>()->gate.fill_(1.0);  // let the pure-BEV layer speak
    save_policy_checkpoint(model, testing::tiny_stats(), tmp.path() + "/ckpt");
  }
  auto policy = Policy::load(tmp.path() + "/ckpt");
  EXPECT_TRUE(policy.uses_lidar());
  auto obs = sample_observation(10, 7);
  auto chunk = policy.act(obs);
  for (float v : chunk.values) EXPECT_TRUE(std::isfinite(v));
  bool bev_stage = false;
  for (const auto& [stage, ms] : policy.last_stage_ms()) bev_stage |= stage == "bev";
  EXPECT_TRUE(bev_stage);
  auto moved = obs;
  for (size_t i = 0; i < moved.points.size(); i += 5) moved.points[i] += 3.0f;  // the cloud shifted 3 m forward
  EXPECT_FALSE(same(policy.act(moved), chunk));
  EXPECT_TRUE(same(policy.act(moved, parse_ablation("no-bev")), policy.act(obs, parse_ablation("no-bev"))));
  auto with_nan = obs;
  with_nan.points.insert(with_nan.points.end(), {NAN, 0.0f, 0.0f, 0.0f, 0.0f});  // dropped by the pillariser
  EXPECT_TRUE(same(policy.act(with_nan), chunk));
  auto broken = obs;
  broken.points.pop_back();
  EXPECT_NE(error_of([&] { policy.act(broken); }).find("observation.points"), std::string::npos);
}

}  // namespace
}  // namespace sensvla::policy
