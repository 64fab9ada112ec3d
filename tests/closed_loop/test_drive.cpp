// The closed-loop harness in the simulator (issue 31 "Harness"): the expert
// drives through the runtime as well as it drives alone, zero commands
// nothing, a fixed seed with fixed latency repeats exactly, faults switch
// the modes the SPEC names, and an episode's MCAP holds what the runtime
// saw and did.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include <nlohmann/json.hpp>

#include "closed_loop/drive.h"
#include "closed_loop/episode.h"
#include "closed_loop/report.h"
#include "io/mcap_reader.h"
#include "io/ros_messages.h"
#include "io/runtime_messages.h"
#include "test_util.h"

namespace sensvla::loop {
namespace {

using runtime::Mode;

DriveOptions options(const std::string& policy, const std::string& scenario, double duration, uint64_t seed = 3) {
  DriveOptions o;
  o.policy = policy;
  o.scenario = scenario;
  o.duration_s = duration;
  o.seed = seed;
  return o;
}

// The first time at or after `from` the episode was in `mode` (-1: never).
double first_in(const EpisodeResult& e, Mode mode, double from = 0) {
  for (const auto& k : e.ticks)
    if (k.t >= from && k.mode == mode) return k.t;
  return -1;
}

TEST(ClosedLoopHarness, ExpertThroughTheRuntimeCompletesItsLoadingCycles) {
  int cycles = 0, expert = 0;
  for (uint64_t seed : {3u, 4u}) {
    const EpisodeResult e = run_episode(options("expert", "loading", 75, seed), 0, nullptr);
    EXPECT_EQ(e.collisions, 0) << "seed " << seed;
    EXPECT_TRUE(e.success) << "seed " << seed;
    EXPECT_GT(e.chunks, 300);
    EXPECT_EQ(e.deadline_misses, 0);
    cycles += e.cycles, expert += e.expert_cycles;
  }
  ASSERT_GE(expert, 2);
  EXPECT_GE(cycles, 0.9 * expert) << cycles << " of the scripted operator's " << expert;
}

TEST(ClosedLoopHarness, ExpertThroughTheRuntimeFinishesTheTunnel) {
  const EpisodeResult e = run_episode(options("expert", "driving", 90), 0, nullptr);
  EXPECT_TRUE(e.tunnel_exit);
  EXPECT_EQ(e.collisions, 0);
  EXPECT_TRUE(e.success);
  EXPECT_GT(e.tunnel_progress_m, 0.9 * e.tunnel_length_m) << "expert alone: " << e.expert_tunnel_progress_m;
  EXPECT_LT(e.path_deviation_m, 1.0);
}

TEST(ClosedLoopHarness, ZeroCommandsNothingAndNeverCollides) {
  const EpisodeResult e = run_episode(options("zero", "loading", 20), 0, nullptr);
  EXPECT_EQ(e.cycles, 0);
  EXPECT_EQ(e.collisions, 0);
  EXPECT_FALSE(e.success);
  const auto& a = e.ticks.front();
  const auto& b = e.ticks.back();
  EXPECT_LT(std::hypot(b.x - a.x, b.y - a.y), 0.2);
  for (const auto& k : e.ticks) EXPECT_EQ(k.cmd_vx, 0.0);
}

nlohmann::json without_wall_clock(nlohmann::json doc) {
  for (auto& e : doc["episodes"]) e.erase("compute_ms"), e.erase("wall_s"), e.erase("cpu");
  return doc;
}

TEST(ClosedLoopHarness, FixedLatencyRepeatsExactly) {
  DriveOptions o = options("expert", "loading", 15);
  o.episodes = 2;
  o.faults = "camera_front:freeze@5-7,odom:delay:60@9";
  o.executor = runtime::ExecutorKind::Ensemble;
  const auto a = without_wall_clock(closed_loop_json(drive(o)));
  const auto b = without_wall_clock(closed_loop_json(drive(o)));
  EXPECT_EQ(a.dump(), b.dump());
  EXPECT_EQ(a["episodes"].size(), 2u);
  EXPECT_NE(a["episodes"][0]["seed"], a["episodes"][1]["seed"]);
}

TEST(ClosedLoopHarness, CameraBlackoutIsNoCameraThenNominalAgain) {
  DriveOptions o = options("expert", "loading", 16);
  o.faults = "cameras:black@6-9";
  const EpisodeResult e = run_episode(o, 0, nullptr);
  const double entered = first_in(e, Mode::NoCamera, 5);
  ASSERT_GE(entered, 0);
  // The first black frame is stamped >= 6 s and arrives after its latency;
  // the mode follows within 2 ticks of that (SPEC §10).
  EXPECT_GE(entered, 6.0);
  EXPECT_LE(entered, 6.0 + 0.1 + 0.08 + 0.08);  // camera period + transport + 2 ticks
  // Clear from the first healthy frame after 9 s, nominal 25 ticks later.
  const double back = first_in(e, Mode::Nominal, entered);
  EXPECT_GE(back, 9.0 + 1.0 - 0.05);
  EXPECT_LE(back, 9.0 + 0.1 + 0.08 + 1.0 + 0.08);
  EXPECT_EQ(e.safety_stops, 0);
  EXPECT_GT(e.faults.blackened, 50);
}

TEST(ClosedLoopHarness, OdometryLossStopsWithinTheRampLimit) {
  DriveOptions o = options("expert", "driving", 20);
  o.faults = "odom:drop@10";
  const EpisodeResult e = run_episode(o, 0, nullptr);
  const double stopping = first_in(e, Mode::Stopping, 9);
  ASSERT_GE(stopping, 0);
  EXPECT_LE(stopping, 10.0 + 0.1 + 0.08 + 0.05);  // stale past 100 ms after the last stamp
  EXPECT_EQ(e.safety_stops, 1);
  double prev = NAN;
  for (const auto& k : e.ticks) {
    if (k.t < stopping) continue;
    if (!std::isnan(prev)) {
      EXPECT_LE(std::fabs(k.cmd_vx) - std::fabs(prev), 1e-9);
      EXPECT_LE(std::fabs(prev - k.cmd_vx), 1.5 * 0.04 + 1e-9);  // ≤ 1.5 m/s²
    }
    prev = k.cmd_vx;
  }
  EXPECT_EQ(e.ticks.back().mode, Mode::Stopped);
  EXPECT_LT(std::fabs(e.ticks.back().vx), 0.05);
}

TEST(ClosedLoopHarness, EpisodeMcapHoldsWhatTheRuntimeSawAndDid) {
  sensvla::testing::TempDir tmp;
  DriveOptions o = options("expert", "loading", 40);
  o.out_dir = tmp.path();
  o.faults = "lidar_rear:sparse@5-8";
  const DriveResult r = drive(o);
  write_drive_outputs(r, tmp.path());
  ASSERT_EQ(r.episodes.size(), 1u);
  std::map<std::string, int> count;
  int64_t sparse_status = 0;
  auto reader = io::McapReader::open(r.episodes[0].mcap);
  reader->read_messages({}, [&](const io::MessageView& m) {
    ++count[m.channel->topic];
    if (m.channel->topic == "/runtime/status") {
      const auto s = io::decode<io::msg::DiagnosticArray>(m.data, m.size);
      for (const auto& kv : s.status.at(0).values)
        if (kv.key == "reason" && kv.value.find("lidar_rear: sparse") != std::string::npos) ++sparse_status;
    }
  });
  const int ticks = static_cast<int>(r.episodes[0].ticks.size());
  EXPECT_EQ(count["/vehicle/command"], ticks);
  EXPECT_EQ(count["/policy/path"], r.episodes[0].chunks);
  EXPECT_GE(count["/runtime/status"], 40);  // 1 Hz and every transition
  EXPECT_GT(sparse_status, 0);
  EXPECT_GT(count["/ground_truth/events"], 0);
  for (const char* t : {"/sensors/camera_front/image/compressed", "/sensors/lidar_rear/points", "/sensors/imu_cab",
                        "/vehicle/odom", "/vehicle/joints", "/tf_static", "/task/prompt"})
    EXPECT_GT(count[t], 0) << t;
  for (const char* f : {"closed_loop.json", "report.md", "episode_000_top.png", "episode_000_commands.png"})
    EXPECT_TRUE(std::filesystem::exists(tmp.file(f))) << f;
  const auto doc = nlohmann::json::parse(sensvla::testing::read_bytes(tmp.file("closed_loop.json")));
  for (const char* key : {"seed", "success", "duration_s", "cycles", "dumped_m3", "mean_cycle_s", "tunnel_progress_m",
                          "collisions", "min_clearance_m", "path_deviation_m", "max_chunk_jump", "jerk_rms", "mode_s",
                          "safety_stops", "deadline_misses", "inference_ms", "mcap"})
    EXPECT_TRUE(doc["episodes"][0].contains(key)) << key;
  EXPECT_EQ(doc["episodes"][0]["mode_s"].size(), 5u);
  EXPECT_TRUE(doc["summary"].contains("success_rate"));
}

TEST(ClosedLoopHarness, BadOptionsAreOneLineBadInput) {
  DriveOptions o = options("/no/such/checkpoint", "loading", 10);
  EXPECT_NE(sensvla::testing::error_of([&] { validate(o); }).find("--policy"), std::string::npos);
  o = options("expert", "loading", 10);
  o.faults = "cameras:melt@3";
  EXPECT_NE(sensvla::testing::error_of([&] { validate(o); }).find("--faults"), std::string::npos);
  o = options("expert", "mining", 10);
  EXPECT_NE(sensvla::testing::error_of([&] { validate(o); }).find("--scenario"), std::string::npos);
  EXPECT_NE(sensvla::testing::error_of([] { LatencyModel::parse("fixed:-3"); }).find("--latency"), std::string::npos);
}

TEST(ClosedLoopHarness, DriveCommandRefusesBadInputWithExitTwo) {
  using sensvla::testing::run;
  const std::string bin = sensvla::testing::sensvla_binary() + " drive --quiet ";
  for (const std::string args : {"--policy /no/such/dir", "--policy expert --faults cameras:black@x",
                                 "--policy expert --executor fast", "--policy expert --latency fixed:0",
                                 "--policy expert --scenario mining", "--policy expert --device cuda:9"}) {
    const auto r = run(bin + args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << args;
  }
  // A directory that is not a checkpoint: one line naming what is missing.
  sensvla::testing::TempDir tmp;
  const auto r = run(bin + "--policy " + tmp.path());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  const auto help = run(sensvla::testing::sensvla_binary() + " drive --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--executor"), std::string::npos);
}

TEST(ClosedLoopHarness, ServeAndSimulatedBridgeRefuseBadInputWithExitTwo) {
  using sensvla::testing::run;
  const std::string bin = sensvla::testing::sensvla_binary();
  for (const std::string args :
       {"serve --checkpoint /no/such/dir", "serve --policy foo", "serve --policy expert --executor x",
        "serve --policy zero --domain 999", "bridge --simulate --scenario mining",
        "bridge --simulate --faults cameras:melt@1"}) {
    const auto r = run("timeout 30 " + bin + " " + args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << args;
  }
}

TEST(ClosedLoopHarness, DriveCommandJsonIsTheDocument) {
  const auto r = sensvla::testing::run(sensvla::testing::sensvla_binary() +
                                       " drive --policy zero --scenario driving --duration 4 --quiet --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["policy"], "zero");
  EXPECT_EQ(doc["scenario"], "driving");
  EXPECT_EQ(doc["episodes"].size(), 1u);
}

}  // namespace
}  // namespace sensvla::loop
