// A tiny checkpoint in the closed loop: sensVLA and the baseline, random
// weights, drive short episodes through the model source (observations from
// the live recording, masks, rtc guidance) without crashing, and the
// watchdog's masks reach the model: sensVLA keeps driving on lidar without
// cameras, the baseline stops.
#include <gtest/gtest.h>

#include "closed_loop/chunk_source.h"
#include "closed_loop/drive.h"
#include "closed_loop/episode.h"
#include "policy/checkpoint.h"
#include "policy/model.h"
#include "policy/policy_test_util.h"

namespace sensvla::loop {
namespace {

using runtime::Mode;
namespace pt = policy::testing;

struct TinyCheckpoints : ::testing::Test {
  static void SetUpTestSuite() {
    tmp = new sensvla::testing::TempDir;
    auto config = pt::tiny_config(pt::write_tiny_vlm(tmp->path()));
    auto bev = pt::write_tiny_bev(tmp->path(), config);
    torch::manual_seed(5);
    auto sensvla = policy::build_policy_model(config, policy::ModelKind::SensVLA, torch::kCPU, "", bev);
    policy::save_policy_checkpoint(sensvla, pt::tiny_stats(), tmp->path() + "/sensvla");
    auto baseline = policy::build_policy_model(config, policy::ModelKind::Baseline, torch::kCPU);
    policy::save_policy_checkpoint(baseline, pt::tiny_stats(), tmp->path() + "/baseline");
  }
  static void TearDownTestSuite() { delete tmp; }
  static sensvla::testing::TempDir* tmp;

  static DriveOptions options(const std::string& which, double duration) {
    DriveOptions o;
    o.policy = tmp->path() + "/" + which;
    o.scenario = "loading";
    o.duration_s = duration;
    o.seed = 11;
    return o;
  }
};
sensvla::testing::TempDir* TinyCheckpoints::tmp = nullptr;

double first_in(const EpisodeResult& e, Mode mode, double from) {
  for (const auto& k : e.ticks)
    if (k.t >= from && k.mode == mode) return k.t;
  return -1;
}

TEST_F(TinyCheckpoints, SensvlaDrivesEpisodesWithEveryExecutor) {
  auto source = make_model_source(tmp->path() + "/sensvla", "cpu");
  EXPECT_EQ(source->name(), "sensvla");
  for (auto kind : {runtime::ExecutorKind::Receding, runtime::ExecutorKind::Ensemble, runtime::ExecutorKind::Rtc}) {
    DriveOptions o = options("sensvla", 6);
    o.executor = kind;
    const EpisodeResult e = run_episode(o, 0, source.get());
    // History needs 2 s of past before the first observation; after that
    // every request is served.
    EXPECT_GT(e.chunks, 15) << runtime::executor_kind_name(kind);
    EXPECT_LT(e.compute_failures, 2.5 / 0.04) << runtime::executor_kind_name(kind);
    EXPECT_EQ(e.deadline_misses, 0);
    EXPECT_GT(e.mode_s[static_cast<int>(Mode::Nominal)], 2.0);
    bool moved = false;
    for (const auto& k : e.ticks) moved |= k.cmd_vx != 0 || k.cmd_articulation != 0;
    EXPECT_TRUE(moved) << "the model's chunks drive the machine";
  }
}

TEST_F(TinyCheckpoints, WithoutCamerasSensvlaGoesOnAndTheBaselineStops) {
  {
    DriveOptions o = options("sensvla", 8);
    o.faults = "cameras:drop@4";
    const EpisodeResult e = drive(o).episodes.at(0);
    EXPECT_GE(first_in(e, Mode::NoCamera, 4), 4.0);
    EXPECT_EQ(e.safety_stops, 0);
    EXPECT_LT(first_in(e, Mode::Stopping, 3), 0);
  }
  {
    DriveOptions o = options("baseline", 8);
    o.faults = "cameras:drop@4";
    const DriveResult r = drive(o);
    EXPECT_EQ(r.policy_name, "baseline");
    const EpisodeResult& e = r.episodes.at(0);
    const double stop = first_in(e, Mode::Stopping, 3);
    EXPECT_GE(stop, 4.0);
    EXPECT_LE(stop, 4.0 + 0.2 + 0.1 + 0.08);  // staleness limit + a frame period + 2 ticks
    EXPECT_EQ(e.safety_stops, 1);
  }
}

TEST_F(TinyCheckpoints, MeasuredLatencyUsesTheComputeTime) {
  DriveOptions o = options("baseline", 5);
  o.latency = LatencyModel::parse("measured");
  const EpisodeResult e = drive(o).episodes.at(0);
  ASSERT_GT(e.chunks, 5);
  // Chunks arrive on the first tick at or after their computation ended.
  EXPECT_GE(e.inference_p50_ms, e.compute_p50_ms - 1e-9);
  EXPECT_GT(e.compute_p50_ms, 0.5);
}

}  // namespace
}  // namespace sensvla::loop
