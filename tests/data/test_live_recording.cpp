// Live recordings against the file path: a simulated sequence replayed
// message by message into a LiveRecording gives, at every kept tick, the
// file's sample bit for bit (with and without pruning behind it); the
// builder files out-of-order stamps as load_recording does; a corrupt
// message is a problem line, never an exception.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

#include "data/assembler.h"
#include "data/live_recording.h"
#include "data/recording.h"
#include "data/recording_builder.h"
#include "data/sample.h"
#include "data/sync.h"
#include "data_test_util.h"
#include "io/ros_messages.h"
#include "live_replay.h"
#include "sim/simulator.h"
#include "test_util.h"

namespace sensvla::data {
namespace {

using testing::kBaseNs;
using testing::kMs;

// Everything the policy reads, compared exactly (floats by value: NaN is
// never produced by the assembler).
void expect_same_sample(const Sample& file, const Sample& live) {
  EXPECT_EQ(live.sequence, file.sequence);
  EXPECT_EQ(live.task_group, file.task_group);
  EXPECT_EQ(live.prompt, file.prompt);
  for (int i = 0; i < Topics::kCameras; ++i) {
    EXPECT_EQ(live.cameras[i].width, file.cameras[i].width);
    EXPECT_EQ(live.cameras[i].height, file.cameras[i].height);
    EXPECT_TRUE(live.cameras[i].pixels == file.cameras[i].pixels) << "camera " << i;
  }
  EXPECT_TRUE(live.points == file.points) << live.point_count() << " vs " << file.point_count() << " points";
  EXPECT_TRUE(live.state == file.state);
  EXPECT_TRUE(live.history == file.history);
  EXPECT_TRUE(live.actions.empty());
}

struct Simulated {
  testing::TempDir dir;
  std::string path;
  std::shared_ptr<const Recording> file;
  std::vector<int64_t> kept;
};

// 6 s with the demo preset's timing (jitter, latency, drops): kept ticks
// lie in [2 s, 4 s] (2 s of history before, 2 s of chunk after).
std::unique_ptr<Simulated> simulate(const std::string& scenario) {
  auto s = std::make_unique<Simulated>();
  sim::SimOptions o;
  o.scenario = scenario;
  o.duration_s = 6;
  o.seed = 7;
  o.write_bev = false;
  o.force_outage.clear();
  s->path = sim::simulate_sequence(o, 0, s->dir.file("seq.mcap")).path;
  s->file = std::make_shared<const Recording>(load_recording(s->path));
  for (const auto& d : sync_ticks(*s->file, DataConfig{}))
    if (d.reason == Discard::Kept) s->kept.push_back(d.t0_ns);
  return s;
}

// A sweep is logged when it ends (100 ms after its stamp, the sweep start)
// plus its latency; a camera frame ~25 ms after its stamp; the odometry
// sample after t0 that brackets it (25 Hz) within ~45 ms. By t0 + 200 ms
// everything a sample at t0 reads has been logged.
constexpr uint64_t kSettle = 200 * kMs;

void replay_and_compare(const Simulated& s, bool prune) {
  const DataConfig config;
  const auto messages = testing::read_messages(s.path);
  LiveRecording live(s.file->name, s.file->task_group);
  SampleAssembler file_assembler(s.file, config);
  SampleAssembler live_assembler(live.shared_recording(), config, live.message_source());
  size_t next = 0;
  size_t most_payloads = 0;
  for (int64_t t0 : s.kept) {
    testing::replay_until(messages, static_cast<uint64_t>(t0) + kSettle, &next, &live);
    if (prune) live.prune(LiveRecording::horizon(config, t0));
    most_payloads = std::max(most_payloads, live.payload_count());
    ASSERT_EQ(decide_live(live.recording(), config, t0), Discard::Kept) << t0;
    Sample from_file, from_live;
    file_assembler.assemble(t0, &from_file, true, nullptr, false);
    live_assembler.assemble(t0, &from_live, true, nullptr, false);
    SCOPED_TRACE("t0 " + std::to_string(t0));
    expect_same_sample(from_file, from_live);
    ASSERT_GT(from_file.point_count(), 0);
  }
  if (prune) {
    // Cameras at 15 Hz and lidars at 10 Hz over the horizon (~2.6 s) and the
    // 200 ms ahead: well under the 6 s recording's 2 x 90 + 2 x 60 payloads.
    EXPECT_LE(most_payloads, 2u * 45 + 2u * 30);
    EXPECT_GE(live.recording().odom.stamps.front(), LiveRecording::horizon(config, s.kept.back()) - 40 * kMs);
  }
}

TEST(LiveRecording, SampleAtEveryKeptTickEqualsTheFileSampleBitForBit) {
  const auto s = simulate("loading");
  ASSERT_GE(s->kept.size(), 30u);
  replay_and_compare(*s, /*prune=*/false);
}

TEST(LiveRecording, PruningBehindTheTicksChangesNoSample) {
  const auto s = simulate("driving");
  ASSERT_GE(s->kept.size(), 30u);
  replay_and_compare(*s, /*prune=*/true);
}

TEST(LiveRecording, PruneKeepsTheNewestEntryOfEveryStream) {
  const auto s = simulate("loading");
  LiveRecording live(s->file->name);
  for (const auto& m : testing::read_messages(s->path)) live.add(m.topic, m.log_time, m.bytes.get()->data(), m.bytes->size());
  live.prune(std::numeric_limits<int64_t>::max());
  const Recording& r = live.recording();
  EXPECT_EQ(r.odom.size(), 1u);
  EXPECT_EQ(r.odom.stamps.back(), s->file->odom.stamps.back());
  EXPECT_EQ(r.command.size(), 1u);
  EXPECT_EQ(r.prompt.size(), 1u);
  for (int i = 0; i < Topics::kImus; ++i) EXPECT_EQ(r.imu[i].size(), 1u);
  EXPECT_EQ(live.payload_count(), 4u);  // the newest frame of each camera, the newest sweep of each lidar
  EXPECT_TRUE(r.calibration_problem.empty()) << r.calibration_problem;
  EXPECT_EQ(r.frames.size(), s->file->frames.size());
}

// Out-of-order stamps (re-stamped messages keep their place in the file):
// filed in stamp order with the file's backwards steps, as load_recording.
TEST(LiveRecording, OutOfOrderStampsAsLoadRecordingSeesThem) {
  testing::TempDir dir;
  testing::Fixture f;
  f.restamp = [](const std::string& topic, int i, int64_t stamp) {
    if (topic == "/sensors/imu_cab" && i == 120) return stamp - 35 * kMs;
    if (topic == "/vehicle/odom" && (i == 50 || i == 51)) return stamp - 90 * kMs;
    return stamp;
  };
  const std::string path = testing::write_fixture(dir.file("restamped.mcap"), f);
  const Recording file = load_recording(path);
  ASSERT_EQ(file.backwards.size(), 2u);
  LiveRecording live("restamped");
  for (const auto& m : testing::read_messages(path, io::ReadOptions::Order::File)) live.add(m.topic, m.log_time, m.bytes);
  const Recording& r = live.recording();
  EXPECT_EQ(r.imu[2].stamps, file.imu[2].stamps);
  EXPECT_EQ(r.odom.stamps, file.odom.stamps);
  EXPECT_TRUE(std::is_sorted(r.odom.stamps.begin(), r.odom.stamps.end()));
  ASSERT_EQ(r.backwards.size(), file.backwards.size());
  for (size_t k = 0; k < r.backwards.size(); ++k) {
    EXPECT_EQ(r.backwards[k].topic, file.backwards[k].topic);
    EXPECT_EQ(r.backwards[k].previous_ns, file.backwards[k].previous_ns);
    EXPECT_EQ(r.backwards[k].stamp_ns, file.backwards[k].stamp_ns);
  }
  for (size_t k = 0; k < r.odom.size(); ++k) EXPECT_EQ(r.odom.values[k].vx, file.odom.values[k].vx);
  // The index of both agrees tick by tick.
  const auto a = sync_ticks(file, DataConfig{}), b = sync_ticks(r, DataConfig{});
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) EXPECT_EQ(a[k].reason, b[k].reason) << k;
}

TEST(LiveRecording, CalibrationIsResolvedAsSoonAsItArrives) {
  testing::TempDir dir;
  const std::string path = testing::write_fixture(dir.file("f.mcap"), testing::Fixture{});
  const auto messages = testing::read_messages(path);
  auto is_info = [](const std::string& t) { return t == Topics::camera_info[0] || t == Topics::camera_info[1]; };
  LiveRecording live("f");
  for (const auto& m : messages)
    if (m.topic != Topics::tf_static && !is_info(m.topic)) live.add(m.topic, m.log_time, m.bytes);
  EXPECT_EQ(live.recording().calibration_problem, "no CameraInfo on /sensors/camera_front/camera_info");
  for (const auto& m : messages)
    if (is_info(m.topic)) live.add(m.topic, m.log_time, m.bytes);
  EXPECT_EQ(live.recording().calibration_problem.rfind("no /tf_static transform from '", 0), 0u)
      << live.recording().calibration_problem;
  for (const auto& m : messages)
    if (m.topic == Topics::tf_static) {
      live.add(m.topic, m.log_time, m.bytes);
      break;  // the first one is enough
    }
  EXPECT_TRUE(live.recording().calibration_problem.empty()) << live.recording().calibration_problem;
  const Recording file = load_recording(path);
  ASSERT_EQ(live.recording().frames.size(), file.frames.size());
  for (const auto& [frame, pose] : file.frames)
    EXPECT_EQ(live.recording().frames.at(frame).translation, pose.translation) << frame;
}

std::vector<uint8_t> truncated(std::vector<uint8_t> bytes, size_t keep) {
  bytes.resize(std::min(bytes.size(), keep));
  return bytes;
}

TEST(RecordingBuilder, CorruptPayloadsAreProblemLinesNotExceptions) {
  Recording r;
  r.path = "live:test";
  RecordingBuilder builder(&r);
  io::msg::Odometry odom;
  odom.header.stamp = io::time_from_ns(kBaseNs);
  odom.pose.pose.orientation.w = 1;
  const auto good_odom = io::encode(odom);
  io::msg::Imu imu;
  imu.header.frame_id = "imu_front";
  imu.linear_acceleration.x = std::nan("");
  io::msg::CompressedImage jpeg;
  jpeg.format = "jpeg";
  jpeg.data = {0xff, 0xd8, 0x00, 0x01};  // not a JPEG beyond its first marker
  io::msg::Image raw;
  raw.encoding = "bgr8";
  raw.width = raw.height = 2;
  struct Bad {
    const char* topic;
    std::vector<uint8_t> bytes;
  };
  const std::vector<Bad> bad = {
      {Topics::odom, truncated(good_odom, 20)},
      {Topics::imu[0], io::encode(imu)},
      {Topics::camera_compressed[0], io::encode(jpeg)},
      {Topics::camera_raw[1], io::encode(raw)},
      {Topics::lidar[0], io::encode(io::msg::PointCloud2{})},  // no x, y, z, intensity, t fields
      {Topics::tf_static, {1, 2, 3}},
      {Topics::prompt, {}},
  };
  uint64_t log_time = 100;
  for (const auto& b : bad) {
    RecordingBuilder::Added added;
    EXPECT_NO_THROW(added = builder.add(b.topic, log_time, 0, b.bytes.data(), b.bytes.size())) << b.topic;
    EXPECT_FALSE(added.kept) << b.topic;
    ASSERT_FALSE(r.problems.empty()) << b.topic;
    const std::string& line = r.problems.back();
    EXPECT_NE(line.find("live:test: log time " + std::to_string(log_time) + ": topic " + b.topic + ": message dropped: "),
              std::string::npos)
        << line;
    ++log_time;
  }
  EXPECT_EQ(r.problems.size(), bad.size());
  EXPECT_EQ(r.odom.size() + r.imu[0].size() + r.camera[0].size() + r.camera[1].size() + r.lidar[0].size() + r.prompt.size(), 0u);
  // The stream goes on after a bad message.
  const auto added = builder.add(Topics::odom, log_time, 0, good_odom.data(), good_odom.size());
  EXPECT_TRUE(added.kept);
  EXPECT_FALSE(added.heavy);
  EXPECT_EQ(r.odom.size(), 1u);
}

TEST(LiveRecording, CorruptMessagesAreDroppedAndNothingIsStored) {
  LiveRecording live("bad");
  const std::vector<uint8_t> junk = {9, 9, 9};
  EXPECT_NO_THROW(live.add(Topics::lidar[0], 5, junk.data(), junk.size()));
  EXPECT_NO_THROW(live.add(Topics::camera_compressed[0], 6, std::make_shared<const std::vector<uint8_t>>(junk)));
  EXPECT_EQ(live.payload_count(), 0u);
  const auto problems = live.take_problems();
  ASSERT_EQ(problems.size(), 2u);
  EXPECT_NE(problems[0].find("live:bad: log time 5: topic /sensors/lidar_front/points: message dropped"), std::string::npos)
      << problems[0];
  EXPECT_TRUE(live.recording().problems.empty());
}

}  // namespace
}  // namespace sensvla::data
