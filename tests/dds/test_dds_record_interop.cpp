// What the node will publish, recorded live, read back by independent
// tools: /runtime/status (DiagnosticArray from RuntimeStatus), /policy/path
// (Path from a chunk) and /vehicle/command go over the loopback wire into
// the recorder (dds/recorder.h); the Python `mcap` reader with
// `mcap-ros2-support` (scripts/reference/mcap_read.py) decodes the file from
// the schemas embedded in it, and every message must decode to the fields
// we published, in order. Also checks the status and path conversions
// against SPEC §10 and §1 by hand.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "dds/recorder.h"
#include "dds/runtime_topics.h"
#include "dds_test_util.h"
#include "test_util.h"

namespace sensvla::dds {
namespace {

using namespace testing;
using nlohmann::json;
using sensvla::testing::reference_python;
using sensvla::testing::run_reference;
using sensvla::testing::TempDir;

runtime::Chunk chunk_with_steps(int64_t t0, std::mt19937& rng) {
  runtime::Chunk c;
  c.obs_stamp_ns = t0;
  c.steps = 10;
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int k = 0; k < c.steps; ++k) {
    for (auto& a : c.actions[k]) a = u(rng);
  }
  return c;
}

TEST(DdsRuntimeTopics, StatusFollowsSpec10) {
  runtime::RuntimeStatus st;
  st.mode = runtime::Mode::NoLidar;
  st.level = 1;
  st.reason = "lidar_rear: stale, newest message 412 ms old (limit 300 ms)";
  st.inference_ms = 118.25;
  st.chunk_age_ms = -1;
  st.deadline_misses = 3;
  const auto m = status_message(st, 1'700'000'000'123'000'000);
  EXPECT_EQ(m.header.stamp.sec, 1'700'000'000);
  EXPECT_EQ(m.header.stamp.nanosec, 123'000'000u);
  ASSERT_EQ(m.status.size(), 1u);
  EXPECT_EQ(m.status[0].name, "sensvla/runtime");
  EXPECT_EQ(m.status[0].level, 1);
  EXPECT_EQ(m.status[0].message, "no_lidar");
  std::vector<std::pair<std::string, std::string>> kv;
  for (const auto& v : m.status[0].values) kv.emplace_back(v.key, v.value);
  EXPECT_EQ(kv, (std::vector<std::pair<std::string, std::string>>{
                    {"mode", "no_lidar"}, {"reason", st.reason}, {"inference_ms", "118.2"},
                    {"chunk_age_ms", "-1.0"}, {"deadline_misses", "3"}}));
}

TEST(DdsRuntimeTopics, PathIsTheRunningSumOfTheChunksDisplacements) {
  std::mt19937 rng(4);
  const runtime::Chunk c = chunk_with_steps(5'000'000'000, rng);
  const auto p = path_message(c, 200'000'000);
  EXPECT_EQ(p.header.frame_id, "base_link");
  EXPECT_EQ(io::time_to_ns(p.header.stamp), 5'000'000'000u);
  ASSERT_EQ(p.poses.size(), 11u);
  double x = 0, y = 0;
  for (int k = 0; k <= 10; ++k) {
    EXPECT_EQ(io::time_to_ns(p.poses[k].header.stamp), 5'000'000'000u + k * 200'000'000u) << k;
    EXPECT_DOUBLE_EQ(p.poses[k].pose.position.x, x) << k;
    EXPECT_DOUBLE_EQ(p.poses[k].pose.position.y, y) << k;
    EXPECT_EQ(p.poses[k].pose.orientation.w, 1.0);
    if (k < 10) x += c.actions[k][2], y += c.actions[k][3];
  }
  // Refilling an existing message with a shorter chunk shrinks it.
  runtime::Chunk shorter = c;
  shorter.steps = 3;
  io::msg::Path reused = p;
  fill_path_message(shorter, 200'000'000, &reused);
  EXPECT_EQ(reused.poses.size(), 4u);
  EXPECT_EQ(io::encode(reused), io::encode(path_message(shorter, 200'000'000)));
}

TEST(DdsRecordInterop, RecordedRuntimeTopicsDecodeWithMcapRos2) {
  if (reference_python().empty()) GTEST_SKIP() << "no pinned Python environment (scripts/setup.sh)";
  set_intraprocess_delivery(false);
  TempDir dir;
  const int domain = domains::kRecordInterop;
  Participant pub(loopback(domain, "node"));
  const std::vector<TopicSpec> topics = {topic_spec("/runtime/status"), topic_spec("/policy/path"),
                                         topic_spec("/vehicle/command")};
  std::vector<Writer> writers;
  for (const auto& t : topics) writers.push_back(pub.create_writer(t));

  RecorderOptions ro;
  ro.topics = topics;
  ro.out = dir.file("live.mcap");
  ro.duration_s = 3;
  ro.participant = loopback(domain, "record");
  RecorderReport report;
  std::thread recorder([&] { report = record_topics(ro); });
  for (auto& w : writers) ASSERT_TRUE(w.wait_for_readers(1, 10'000'000'000)) << w.spec().topic;
  std::this_thread::sleep_for(std::chrono::milliseconds(250));

  // What a node publishes: statuses through every mode, a path per chunk, 25 Hz commands.
  std::mt19937 rng(9);
  RandomRuntimeMessages r(9);
  std::map<std::string, std::vector<json>> expected;
  const runtime::Mode modes[] = {runtime::Mode::Stopped, runtime::Mode::Nominal, runtime::Mode::NoCamera,
                                 runtime::Mode::NoLidar, runtime::Mode::Stopping};
  for (int k = 0; k < 20; ++k) {
    const int64_t t = 1'700'000'000'000'000'000 + k * 40'000'000LL;
    runtime::RuntimeStatus st;
    st.mode = modes[k % 5];
    st.level = runtime::mode_level(st.mode);
    st.reason = k % 5 == 1 ? "" : "camera_front: frozen, the same image 3 times in a row";
    st.inference_ms = 80 + k;
    st.chunk_age_ms = k % 3 == 0 ? -1 : 40.5 * k;
    st.deadline_misses = k / 4;
    const auto status = status_message(st, t);
    const auto path = path_message(chunk_with_steps(t, rng), 200'000'000);
    const auto command = r.command();
    ASSERT_TRUE(writers[0].write_message(status));
    ASSERT_TRUE(writers[1].write_message(path));
    ASSERT_TRUE(writers[2].write_message(command));
    expected["/runtime/status"].push_back(io::to_json(status));
    expected["/policy/path"].push_back(io::to_json(path));
    expected["/vehicle/command"].push_back(io::to_json(command));
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
  }
  for (auto& w : writers) EXPECT_TRUE(w.wait_for_acknowledgments(2'000'000'000));
  recorder.join();
  for (const auto& t : report.topics) EXPECT_EQ(t.messages, 20u) << t.topic;

  const auto res = run_reference("mcap_read.py " + ro.out);
  ASSERT_EQ(res.exit_code, 0) << res.err;
  const json doc = json::parse(res.out);
  std::map<std::string, std::vector<json>> decoded;
  std::map<std::string, std::string> schemas;
  for (const auto& m : doc["messages"]) {
    decoded[m["topic"]].push_back(m["message"]);
    schemas[m["topic"]] = m["schema"];
  }
  EXPECT_EQ(schemas["/runtime/status"], "diagnostic_msgs/msg/DiagnosticArray");
  EXPECT_EQ(schemas["/policy/path"], "nav_msgs/msg/Path");
  for (const auto& [topic, want] : expected) {
    ASSERT_EQ(decoded[topic].size(), want.size()) << topic;
    for (size_t i = 0; i < want.size(); ++i) EXPECT_EQ(decoded[topic][i], want[i]) << topic << " #" << i;
  }
}

}  // namespace
}  // namespace sensvla::dds
