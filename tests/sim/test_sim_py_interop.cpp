// Interop (label `interop`) with the official Python libraries of the pinned
// environment, the Python twin of test_sim_interop.cpp: a simulated sequence
// is read by the `mcap` reader decoding with `mcap-ros2-support` from the
// schemas embedded in the file (scripts/reference/mcap_read.py) and by
// `rosbags`' MCAP reader and CDR deserialiser with every type registered
// from the embedded schemas (scripts/reference/rosbags_read.py); every
// message of every SPEC topic must decode, field for field equal to
// sensvla's own decoding. Once with shrunk sensors, every byte compared;
// once with the demo preset's full-size sensors, where uint8[] fields over
// 256 bytes (clouds, JPEGs, the BEV) are compared by length and SHA-256.
// Skipped when the pinned Python environment is missing.
#include <gtest/gtest.h>

#include <functional>
#include <map>

#include <nlohmann/json.hpp>

#include "core/sha256.h"
#include "io/mcap_reader.h"
#include "io/msg_definitions.h"
#include "io/ros_messages.h"
#include "sim/recorder.h"
#include "sim/simulator.h"
#include "test_util.h"

namespace sensvla::sim {
namespace {

using nlohmann::json;
using sensvla::testing::reference_python;
using sensvla::testing::run_reference;
using sensvla::testing::TempDir;

constexpr size_t kNoDigest = ~size_t{0};

// mcap_common.py's digest rule on our JSON: a "data" byte array longer than
// `over` becomes {"length", "sha256"}. NaN and infinities become null first,
// as the Python side writes them (a round trip through the JSON text).
json comparable(const json& message, size_t over) {
  json out = json::parse(message.dump());
  std::function<void(json&)> walk = [&](json& j) {
    if (j.is_array()) {
      for (auto& v : j) walk(v);
      return;
    }
    if (!j.is_object()) return;
    for (auto& [key, value] : j.items()) {
      if (key == "data" && value.is_array() && value.size() > over) {
        std::string bytes;
        for (const auto& b : value) bytes.push_back(static_cast<char>(b.get<uint8_t>()));
        value = {{"length", bytes.size()}, {"sha256", sha256_hex(bytes.data(), bytes.size())}};
      } else {
        walk(value);
      }
    }
  };
  walk(out);
  return out;
}

// The SPEC type of a recorder topic ("" for a topic it does not write).
std::string type_of(const std::string& topic) {
  for (int t = 0; t < kTopicCount; ++t) {
    if (topic == topic_name(t)) return io::full_type_name(topic_type(t));
  }
  return "";
}

void expect_same(const json& ours, const json& theirs, const std::string& where, int* failures) {
  if (ours == theirs) return;
  if (++*failures <= 5) ADD_FAILURE() << where << ": fields differ: " << json::diff(theirs, ours).dump().substr(0, 400);
}

void check_python_readers(const SimOptions& o, const std::string& path, size_t digest_over) {
  TempDir dir;
  const SequenceResult res = simulate_sequence(o, 0, dir.file("s.mcap"));
  // Ours, keyed by (topic, sequence) for mcap and (topic, log time) for
  // rosbags, which reports neither sequence nor publish time.
  std::map<std::pair<std::string, uint32_t>, json> by_sequence;
  std::map<std::pair<std::string, uint64_t>, json> by_time;
  auto reader = io::McapReader::open(res.path);
  reader->read_messages({}, [&](const io::MessageView& m) {
    json j = comparable(io::decode_to_json(m.schema->name, m.data, m.size), digest_over);
    by_sequence[{m.channel->topic, m.sequence}] = j;
    EXPECT_TRUE(by_time.emplace(std::make_pair(m.channel->topic, m.log_time), std::move(j)).second)
        << m.channel->topic << " has two messages at " << m.log_time;
  });
  ASSERT_EQ(by_sequence.size(), res.messages);
  const std::string digest = digest_over == kNoDigest ? "" : " --digest-over " + std::to_string(digest_over);
  const std::string where = o.scenario + " (" + path + ")";

  auto mcap = run_reference("mcap_read.py " + res.path + digest);
  ASSERT_EQ(mcap.exit_code, 0) << mcap.err;
  json got = json::parse(mcap.out);
  EXPECT_EQ(got["profile"], "ros2");
  EXPECT_EQ(got["message_count"], res.messages);
  EXPECT_EQ(got["metadata"]["sensvla"]["scenario"], o.scenario);
  EXPECT_EQ(got["metadata"]["sensvla"]["seed"], std::to_string(o.seed));
  ASSERT_EQ(got["messages"].size(), res.messages) << where;
  std::map<std::string, int> per_topic;
  int failures = 0, digested = 0;
  for (json& m : got["messages"]) {
    digested += m["message"].contains("data") && m["message"]["data"].is_object();
    const std::string topic = m["topic"];
    auto it = by_sequence.find({topic, m["sequence"].get<uint32_t>()});
    ASSERT_NE(it, by_sequence.end()) << topic;
    EXPECT_EQ(m["message_encoding"], "cdr");
    EXPECT_EQ(m["schema"], type_of(topic));
    expect_same(it->second, m["message"], "mcap " + where + " " + topic, &failures);
    ++per_topic[topic];
  }
  for (int t = 0; t < kTopicCount; ++t) EXPECT_GT(per_topic[topic_name(t)], 0) << topic_name(t);
  if (digest_over != kNoDigest) {
    // Every cloud, JPEG and BEV went by digest.
    EXPECT_GE(digested, per_topic["/sensors/lidar_front/points"] + per_topic["/sensors/camera_front/image/compressed"] +
                            per_topic["/ground_truth/bev"]);
  }

  auto rosbags = run_reference("rosbags_read.py " + res.path + digest);
  ASSERT_EQ(rosbags.exit_code, 0) << rosbags.err;
  json rb = json::parse(rosbags.out);
  EXPECT_EQ(rb["message_count"], res.messages);
  EXPECT_EQ(rb["topics"].size(), static_cast<size_t>(kTopicCount));
  EXPECT_EQ(rb["topics"]["/vehicle/command"]["type"], "sensvla_msgs/msg/LoaderCommand");
  ASSERT_EQ(rb["messages"].size(), res.messages) << where;
  uint64_t previous = 0;
  for (json& m : rb["messages"]) {
    const std::string topic = m["topic"];
    const uint64_t t = m["log_time"].get<uint64_t>();
    EXPECT_GE(t, previous) << "rosbags yields in time order";
    previous = t;
    auto it = by_time.find({topic, t});
    ASSERT_NE(it, by_time.end()) << topic << " at " << t;
    EXPECT_EQ(m["schema"], type_of(topic));
    expect_same(it->second, m["message"], "rosbags " + where + " " + topic, &failures);
  }
}

SimOptions options(const char* scenario) {
  SimOptions o;
  o.scenario = scenario, o.duration_s = 1.5, o.seed = 8;
  o.preset.faults.outage_share = o.preset.faults.missing_calibration_share = 0;
  return o;
}

#define REQUIRE_PYTHON() \
  if (reference_python().empty()) GTEST_SKIP() << "no pinned Python environment (run scripts/setup.sh)"

TEST(SimPyInterop, ShrunkSensorsEveryByteEqual) {
  REQUIRE_PYTHON();
  for (const char* scenario : {"loading", "driving"}) {
    SimOptions o = options(scenario);
    for (LidarSpec* l : {&o.preset.lidar_front, &o.preset.lidar_rear}) l->channels = 4, l->columns = 48;
    for (CameraSpec* c : {&o.preset.camera_front, &o.preset.camera_rear}) c->width = 24, c->height = 16;
    o.preset.bev.resolution = 4.0;
    check_python_readers(o, "shrunk sensors", kNoDigest);
  }
}

TEST(SimPyInterop, FullSizeSensorsByDigest) {
  REQUIRE_PYTHON();
  SimOptions o = options("loading");
  o.duration_s = 1.0;  // the shortest sequence the simulator makes
  check_python_readers(o, "demo preset", 256);
}

}  // namespace
}  // namespace sensvla::sim
