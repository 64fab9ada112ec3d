// `sensvla serve` + `sensvla bridge --simulate` as two processes over the
// loopback wire (docs/dds.md "sensvla serve", "bridge --simulate"): the
// closed loop of SPEC §10 across the DDS wire. Each test on a DDS domain of
// its own (tests/dds/dds_test_util.h: 150, 151), bounded in time.
//
// Timing rule on a loaded 2-core machine: the SPEC bounds (mode switched at
// most 2 ticks after a limit is crossed) are checked with 0.5 s of slack for
// the scheduler (a tick, the status write and the read of it each may wait
// for a core); the measured delays are printed, so a run on an idle machine
// shows the real figures. Deadline misses and late ticks are printed, not
// asserted, for the same reason.
#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "dds/dds_test_util.h"
#include "test_util.h"

namespace sensvla::loop {
namespace {

using dds::testing::Background;
using sensvla::testing::sensvla_binary;
using sensvla::testing::TempDir;

constexpr int kCycleDomain = dds::testing::domains::kServeCycle, kRestartDomain = dds::testing::domains::kServeRestart;

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// serve's stdout: the --json-status lines (one JSON object per line), then
// the --json report (a multi-line document starting with a lone "{").
struct ServeOutput {
  std::vector<nlohmann::json> statuses;
  nlohmann::json report;
};

ServeOutput parse_serve(const std::string& path) {
  ServeOutput out;
  std::istringstream in(slurp(path));
  std::string line, doc;
  bool in_doc = false;
  while (std::getline(in, line)) {
    if (!in_doc && line == "{") in_doc = true;
    if (in_doc) {
      doc += line + "\n";
    } else if (!line.empty()) {
      auto j = nlohmann::json::parse(line, nullptr, false);
      if (!j.is_discarded()) out.statuses.push_back(j);
    }
  }
  if (!doc.empty()) out.report = nlohmann::json::parse(doc, nullptr, false);
  return out;
}

// ROS time (s) of the first status line in `mode` at or after `after`; -1 if none.
double first_status(const std::vector<nlohmann::json>& s, const std::string& mode, double after = 0) {
  for (const auto& j : s)
    if (j.value("mode", "") == mode && j.value("t", 0.0) >= after) return j.value("t", 0.0);
  return -1;
}

double now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::string serve_command(const std::string& policy, int domain, double duration_s) {
  return sensvla_binary() + " serve --policy " + policy + " --domain " + std::to_string(domain) +
         " --transport loopback --json-status --json --duration " + std::to_string(duration_s);
}

std::string bridge_command(int domain, double duration_s) {
  return sensvla_binary() + " bridge --simulate --scenario loading --seed 0 --domain " + std::to_string(domain) +
         " --transport loopback --wait-for-node 20 --json --duration " + std::to_string(duration_s);
}

// The scripted operator's command from the bridge, through serve's runtime
// (watchdog, executor, limits) and back as /vehicle/command, moves the
// simulated machine through a full loading cycle (its first dump in `drive`
// comes at ~29 s through the runtime).
TEST(Serve, ExpertThroughTheWireCompletesALoadingCycle) {
  TempDir dir;
  Background serve(serve_command("expert", kCycleDomain, 60), dir.file("serve.out"), dir.file("serve.err"));
  ASSERT_TRUE(serve.started());
  Background bridge(bridge_command(kCycleDomain, 36), dir.file("bridge.out"), dir.file("bridge.err"));
  ASSERT_EQ(bridge.wait(90), 0) << slurp(dir.file("bridge.err"));
  serve.signal(SIGINT);
  ASSERT_EQ(serve.wait(20), 0) << slurp(dir.file("serve.err"));

  const auto b = nlohmann::json::parse(slurp(dir.file("bridge.out")));
  EXPECT_TRUE(b["node_found"].get<bool>());
  EXPECT_GE(b["cycles"].get<int>(), 1) << b.dump(2);
  EXPECT_EQ(b["collisions"].get<int>(), 0);
  // The machine followed the node's commands nearly all the time (held still
  // only while no fresh command had come: before the first, or a stall).
  EXPECT_GT(b["ticks_followed"].get<double>(), 0.9 * b["ticks"].get<double>()) << b.dump(2);
  EXPECT_GT(b["commands_received"].get<int>(), 0.9 * b["ticks"].get<double>());

  const ServeOutput s = parse_serve(dir.file("serve.out"));
  ASSERT_FALSE(s.statuses.empty());
  EXPECT_EQ(s.statuses.front().value("mode", ""), "stopped");  // until every stream has spoken
  EXPECT_GT(first_status(s.statuses, "nominal"), 0);
  ASSERT_TRUE(s.report.is_object()) << slurp(dir.file("serve.out"));
  EXPECT_EQ(s.report["malformed"].get<int>(), 0);
  EXPECT_EQ(s.report["compute_failures"].get<int>(), 0);
  EXPECT_GT(s.report["chunks"].get<int>(), 500);
  EXPECT_GT(s.report["paths_published"].get<int>(), 500);
  std::printf("serve: %lld deadline misses, %lld late ticks, tick jitter p50 %.2f ms p99 %.2f ms, "
              "sensor to command p50 %.1f ms p99 %.1f ms\n",
              s.report["deadline_misses"].get<long long>(), s.report["late_ticks"].get<long long>(),
              s.report["tick_jitter_ms"]["p50"].get<double>(), s.report["tick_jitter_ms"]["p99"].get<double>(),
              s.report["sensor_to_command_ms"]["p50"].get<double>(),
              s.report["sensor_to_command_ms"]["p99"].get<double>());
}

// Polls serve's status lines until `mode` appears after `after`, or timeout.
double wait_for_mode(const std::string& path, const std::string& mode, double after, double timeout_s) {
  double t = -1;
  dds::testing::eventually(
      [&] {
        t = first_status(parse_serve(path).statuses, mode, after);
        return t > 0;
      },
      timeout_s);
  return t;
}

// The bridge killed (SIGKILL: no goodbye on the wire) puts the node in
// `stopping` when its IMUs go stale (50 ms) plus at most 2 ticks, then
// `stopped` (the zero policy stands still, so at once); a new bridge brings
// it back to `nominal` after the 25 clear ticks.
TEST(Serve, KilledBridgeStopsTheNodeAndARestartedOneResumesIt) {
  TempDir dir;
  const std::string out = dir.file("serve.out");
  Background serve(serve_command("zero", kRestartDomain, 90), out, dir.file("serve.err"));
  ASSERT_TRUE(serve.started());
  auto first = std::make_unique<Background>(bridge_command(kRestartDomain, 60), dir.file("b1.out"), dir.file("b1.err"));
  ASSERT_GT(wait_for_mode(out, "nominal", 0, 30), 0) << slurp(dir.file("serve.err")) << slurp(dir.file("b1.err"));
  std::this_thread::sleep_for(std::chrono::seconds(1));
  const double killed = now_s();
  first->signal(SIGKILL);
  EXPECT_GT(first->wait(10), 0);
  first.reset();
  const double stopping = wait_for_mode(out, "stopping", killed - 0.2, 10);
  const double stopped = wait_for_mode(out, "stopped", killed - 0.2, 10);
  ASSERT_GT(stopping, 0);
  ASSERT_GT(stopped, 0);
  std::printf("kill -> stopping %.0f ms, stopping -> stopped %.0f ms\n", (stopping - killed) * 1e3,
              (stopped - stopping) * 1e3);
  EXPECT_LE(stopping - killed, 0.050 + 0.080 + 0.5);  // stale limit + 2 ticks + slack
  EXPECT_GE(stopped, stopping);
  EXPECT_LE(stopped - stopping, 0.080 + 0.5);  // standing still: |vx| < 0.05 at once

  Background second(bridge_command(kRestartDomain, 20), dir.file("b2.out"), dir.file("b2.err"));
  const double resumed = wait_for_mode(out, "nominal", stopped, 30);
  EXPECT_GT(resumed, stopped) << slurp(dir.file("b2.err"));
  std::printf("restart -> nominal after %.2f s\n", resumed - stopped);
  second.signal(SIGTERM);
  EXPECT_EQ(second.wait(20), 0);
  serve.signal(SIGTERM);
  ASSERT_EQ(serve.wait(20), 0) << slurp(dir.file("serve.err"));
  const ServeOutput s = parse_serve(out);
  ASSERT_TRUE(s.report.is_object());
  EXPECT_EQ(s.report["malformed"].get<int>(), 0);
}

}  // namespace
}  // namespace sensvla::loop
