// Interop (label `interop`): a simulated sequence read by @mcap/core's
// indexed reader and decoded by @foxglove/rosmsg2-serialization from the
// schemas embedded in the file (scripts/mcap/read_decode.cjs) must give
// every message, field for field equal to sensvla's own decoding. Sensors
// are shrunk so the JSON dump stays small; the code paths are the same.
// Skipped when node or the npm packages are not installed.
#include <gtest/gtest.h>

#include <map>

#include <nlohmann/json.hpp>

#include "io/mcap_reader.h"
#include "io/ros_messages.h"
#include "sim/recorder.h"
#include "sim/simulator.h"
#include "test_util.h"

namespace sensvla::sim {
namespace {

using nlohmann::json;
using sensvla::testing::run;
using sensvla::testing::source_path;
using sensvla::testing::TempDir;

bool have_node() { return sensvla::testing::have_mcap_node(); }

TEST(SimInterop, McapCoreReadsAndDecodesEveryMessage) {
  if (!have_node()) GTEST_SKIP() << "node or third_party/npm/node_modules missing (run scripts/setup.sh)";
  for (const char* scenario : {"loading", "driving"}) {
    TempDir dir;
    SimOptions o;
    o.scenario = scenario, o.duration_s = 1.5, o.seed = 8;
    for (LidarSpec* l : {&o.preset.lidar_front, &o.preset.lidar_rear}) l->channels = 4, l->columns = 48;
    for (CameraSpec* c : {&o.preset.camera_front, &o.preset.camera_rear}) c->width = 24, c->height = 16;
    o.preset.bev.resolution = 4.0;
    o.preset.faults.outage_share = o.preset.faults.missing_calibration_share = 0;
    const SequenceResult res = simulate_sequence(o, 0, dir.file("s.mcap"));
    auto out = run("node " + source_path("scripts/mcap/read_decode.cjs") + " " + res.path);
    ASSERT_EQ(out.exit_code, 0) << out.err;
    const json got = json::parse(out.out);
    EXPECT_EQ(got["profile"], "ros2");
    EXPECT_EQ(got["message_count"], res.messages);
    EXPECT_EQ(got["metadata"]["sensvla"]["scenario"], scenario);
    EXPECT_EQ(got["metadata"]["sensvla"]["seed"], "8");
    // Ours, keyed by (topic, sequence).
    std::map<std::pair<std::string, uint32_t>, json> ours;
    auto reader = io::McapReader::open(res.path);
    reader->read_messages({}, [&](const io::MessageView& m) {
      ours[{m.channel->topic, m.sequence}] = io::decode_to_json(m.schema->name, m.data, m.size);
    });
    ASSERT_EQ(ours.size(), got["messages"].size());
    std::map<std::string, int> per_topic;
    for (const json& m : got["messages"]) {
      const std::string topic = m["topic"];
      auto it = ours.find({topic, m["sequence"].get<uint32_t>()});
      ASSERT_NE(it, ours.end()) << topic;
      EXPECT_EQ(m["message_encoding"], "cdr");
      if (it->second != m["message"]) {
        ADD_FAILURE() << topic << ": fields differ: " << json::diff(m["message"], it->second).dump().substr(0, 400);
      }
      ++per_topic[topic];
    }
    for (int t = 0; t < kTopicCount; ++t) EXPECT_GT(per_topic[topic_name(t)], 0) << topic_name(t);
  }
}

}  // namespace
}  // namespace sensvla::sim
