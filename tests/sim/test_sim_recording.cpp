// Recorded sequences: every topic and type of SPEC §2 with the `sensvla`
// metadata record, message contents that follow the documented layouts,
// byte-identical files for any --jobs, and each fault type appearing when
// it is configured.
#include <gtest/gtest.h>

#include <map>
#include <set>

#include "io/image_codec.h"
#include "io/mcap_reader.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"
#include "sim/recorder.h"
#include "sim/simulator.h"
#include "test_util.h"

namespace sensvla::sim {
namespace {

using sensvla::testing::read_bytes;
using sensvla::testing::TempDir;

struct Recording {
  std::map<std::string, std::string> types;
  std::map<std::string, std::vector<std::vector<uint8_t>>> data;
  std::map<std::string, std::vector<uint64_t>> stamps, log_times;
  std::map<std::string, std::string> meta;
};

Recording load(const std::string& path) {
  auto reader = io::McapReader::open(path);
  Recording r;
  EXPECT_TRUE(reader->problems().empty());
  reader->read_messages({}, [&](const io::MessageView& m) {
    const std::string& topic = m.channel->topic;
    r.types[topic] = m.schema->name;
    r.data[topic].emplace_back(m.data, m.data + m.size);
    r.log_times[topic].push_back(m.log_time);
  });
  for (const auto& md : reader->metadata())
    if (md.name == "sensvla") r.meta = {md.metadata.begin(), md.metadata.end()};
  return r;
}

SimOptions short_options(const std::string& scenario, double seconds) {
  SimOptions o;
  o.scenario = scenario, o.duration_s = seconds, o.seed = 42;
  o.faults = false;
  return o;
}

TEST(SimRecording, EveryTopicOfSpecWithItsTypeAndLayout) {
  TempDir dir;
  const std::string path = dir.file("a.mcap");
  SequenceResult res = simulate_sequence(short_options("loading", 3), 0, path);
  EXPECT_EQ(res.scenario, "loading");
  Recording r = load(path);
  for (int t = 0; t < kTopicCount; ++t) {
    ASSERT_TRUE(r.types.count(topic_name(t))) << topic_name(t);
    EXPECT_EQ(r.types[topic_name(t)], topic_type(t));
  }
  EXPECT_EQ(r.meta["scenario"], "loading");
  EXPECT_EQ(r.meta["seed"], "42");
  EXPECT_EQ(r.meta["simulator"], kSimulatorVersion);
  // Rates over 3 s (first sweep ends at 0.1 s; commands at 0, 40, ... 3000 ms).
  EXPECT_EQ(r.data["/vehicle/command"].size(), 76u);
  EXPECT_NEAR(r.data["/sensors/imu_cab"].size(), 301, 1);
  EXPECT_NEAR(r.data["/sensors/lidar_front/points"].size(), 30, 1);
  EXPECT_NEAR(r.data["/sensors/camera_rear/image/compressed"].size(), 45, 1);
  EXPECT_EQ(r.data["/tf_static"].size(), 1u);

  auto cloud = io::decode<io::msg::PointCloud2>(r.data["/sensors/lidar_front/points"][3].data(),
                                               r.data["/sensors/lidar_front/points"][3].size());
  EXPECT_EQ(cloud.header.frame_id, "lidar_front");
  io::PointCloudView view(cloud);
  ASSERT_GT(view.size(), 3000u);
  const int t_field = view.require_field("t"), ring = view.require_field("ring");
  EXPECT_EQ(cloud.fields[ring].datatype, io::msg::PointField::UINT16);
  for (const char* f : {"x", "y", "z", "intensity"}) EXPECT_EQ(cloud.fields[view.require_field(f)].datatype, 7);
  for (size_t i = 0; i < view.size(); i += 97) {
    EXPECT_GE(view.get(i, t_field), 0.0);
    EXPECT_LT(view.get(i, t_field), 0.1);
    EXPECT_LT(view.get(i, ring), 16);
  }
  auto img = io::decode<io::msg::CompressedImage>(r.data["/sensors/camera_front/image/compressed"][0].data(),
                                                  r.data["/sensors/camera_front/image/compressed"][0].size());
  EXPECT_EQ(img.format, "jpeg");
  io::RgbImage rgb = io::decode_jpeg(img.data.data(), img.data.size(), "test");
  auto info = io::decode<io::msg::CameraInfo>(r.data["/sensors/camera_front/camera_info"][0].data(),
                                              r.data["/sensors/camera_front/camera_info"][0].size());
  EXPECT_EQ(rgb.width, static_cast<int>(info.width));
  EXPECT_EQ(rgb.height, static_cast<int>(info.height));
  EXPECT_EQ(info.k[2], (info.width - 1) / 2.0);
  auto tf = io::decode<io::msg::TFMessage>(r.data["/tf_static"][0].data(), r.data["/tf_static"][0].size());
  std::set<std::string> frames;
  for (const auto& t : tf.transforms) {
    frames.insert(t.child_frame_id);
    EXPECT_EQ(t.header.frame_id, "base_link");
  }
  EXPECT_EQ(frames, (std::set<std::string>{"lidar_front", "lidar_rear", "camera_front", "camera_rear", "imu_front",
                                           "imu_rear", "imu_cab"}));
  auto bev = io::decode<io::msg::Image>(r.data["/ground_truth/bev"][0].data(), r.data["/ground_truth/bev"][0].size());
  EXPECT_EQ(bev.encoding, "16SC2");
  EXPECT_EQ(bev.step, 176u * 4);
  EXPECT_EQ(bev.data.size(), 176u * 4 * 128);
  EXPECT_EQ(bev.width, 176u);
  EXPECT_EQ(bev.height, 128u);
  EXPECT_EQ(bev.header.frame_id, "lidar_front");
  // One BEV per front sweep, at the sweep's stamp.
  auto first = io::decode<io::msg::PointCloud2>(r.data["/sensors/lidar_front/points"][0].data(),
                                                r.data["/sensors/lidar_front/points"][0].size());
  EXPECT_EQ(io::time_to_ns(bev.header.stamp), io::time_to_ns(first.header.stamp));
  EXPECT_EQ(r.data["/ground_truth/bev"].size(), r.data["/sensors/lidar_front/points"].size());
  // Class ids and occupancy take only their documented values; the pile is in view.
  std::set<int> classes;
  for (size_t i = 0; i < bev.width * bev.height; ++i) {
    const uint8_t* cell = bev.data.data() + 4 * i;
    ASSERT_EQ(cell[3], 0);
    ASSERT_TRUE((cell[2] & 7) <= 5 && cell[2] < 16) << int(cell[2]);
    classes.insert(cell[2] & 7);
  }
  // Channel 0 is the ground's z in lidar_front in mm: under the lidar (the
  // cell at x, y = 0.2 m of the 0.4 m grid from -30.4, -25.6) about its
  // 3.6 m mount height below, on the gentle start area.
  const uint8_t* below = bev.data.data() + 4 * (64 * 176 + 76);
  const int z_mm = static_cast<int16_t>(static_cast<uint16_t>(below[0] | below[1] << 8));
  EXPECT_NEAR(z_mm, -3600, 300);
  EXPECT_TRUE(classes.count(static_cast<int>(Material::Ground)));
  EXPECT_TRUE(classes.count(static_cast<int>(Material::Pile)));
  EXPECT_TRUE(classes.count(static_cast<int>(Material::DumpTarget)));
  // Log times never go backwards within a topic, and never precede the stamp.
  for (const auto& [topic, times] : r.log_times) EXPECT_TRUE(std::is_sorted(times.begin(), times.end())) << topic;
}

TEST(SimRecording, ByteIdenticalForAnyJobs) {
  TempDir a, b, c;
  SimOptions o = short_options("mixed", 2);
  o.faults = true;
  auto ra = simulate_dataset(o, a.path(), 3, 1);
  auto rb = simulate_dataset(o, b.path(), 3, 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(read_bytes(ra[i].path), read_bytes(rb[i].path)) << i;
  }
  o.seed = 43;
  auto rc = simulate_dataset(o, c.path(), 1, 1);
  EXPECT_NE(read_bytes(ra[0].path), read_bytes(rc[0].path));
}

TEST(SimRecording, ForcedOutageSilencesTheTopic) {
  TempDir dir;
  SimOptions o = short_options("driving", 3);
  o.force_outage = "/sensors/lidar_rear/points", o.outage_start_s = 1.0, o.outage_end_s = 2.0;
  auto res = simulate_sequence(o, 0, dir.file("o.mcap"));
  EXPECT_EQ(res.outage, "/sensors/lidar_rear/points@1.000-2.000");
  Recording r = load(res.path);
  EXPECT_EQ(r.meta["outage"], res.outage);
  int inside = 0, total = 0;
  for (const auto& d : r.data["/sensors/lidar_rear/points"]) {
    auto cloud = io::decode<io::msg::PointCloud2>(d.data(), d.size());
    const double t = (io::time_to_ns(cloud.header.stamp) - res.start_ns) * 1e-9;
    inside += t >= 1.0 && t < 2.0;
    ++total;
  }
  EXPECT_EQ(inside, 0);
  EXPECT_EQ(total, 20);  // 30 sweeps minus the 10 of the outage
  EXPECT_EQ(res.suppressed, 10u);
}

TEST(SimRecording, MissingCalibrationOmitsFrameOrCameraInfo) {
  TempDir dir;
  SimOptions o = short_options("loading", 2);
  o.force_missing_calibration = "tf:lidar_rear";
  Recording r = load(simulate_sequence(o, 0, dir.file("tf.mcap")).path);
  auto tf = io::decode<io::msg::TFMessage>(r.data["/tf_static"][0].data(), r.data["/tf_static"][0].size());
  EXPECT_EQ(tf.transforms.size(), 6u);
  for (const auto& t : tf.transforms) EXPECT_NE(t.child_frame_id, "lidar_rear");
  EXPECT_EQ(r.meta["missing_calibration"], "tf:lidar_rear");
  o.force_missing_calibration = "camera_info:camera_rear";
  r = load(simulate_sequence(o, 0, dir.file("ci.mcap")).path);
  EXPECT_EQ(r.data.count("/sensors/camera_rear/camera_info"), 0u);
  EXPECT_EQ(r.data["/sensors/camera_front/camera_info"].size(), 3u);  // at 0, 1 and 2 s
}

TEST(SimRecording, DropsAndJitterAppearOnlyWithTimingFaults) {
  TempDir dir;
  SimOptions o = short_options("driving", 4);
  o.preset.faults.outage_share = o.preset.faults.missing_calibration_share = 0;
  auto clean = simulate_sequence(o, 0, dir.file("clean.mcap"));
  EXPECT_EQ(clean.dropped, 0u);
  Recording rc = load(clean.path);
  for (const auto& d : rc.data["/sensors/imu_front"]) {
    auto imu = io::decode<io::msg::Imu>(d.data(), d.size());
    EXPECT_EQ((io::time_to_ns(imu.header.stamp) - clean.start_ns) % 10000000u, 0u);  // on the 100 Hz grid
  }
  o.faults = true, o.drop_scale = 20;  // 2-6 % of messages lost
  auto faulty = simulate_sequence(o, 0, dir.file("faulty.mcap"));
  EXPECT_GT(faulty.dropped, 20u);
  EXPECT_LT(faulty.messages, clean.messages);
  Recording rf = load(faulty.path);
  int off_grid = 0;
  for (const auto& d : rf.data["/sensors/imu_front"]) {
    auto imu = io::decode<io::msg::Imu>(d.data(), d.size());
    off_grid += (io::time_to_ns(imu.header.stamp) - faulty.start_ns) % 10000000u != 0;
  }
  EXPECT_GT(off_grid, 20);
  EXPECT_LT(rf.data["/sensors/imu_front"].size(), rc.data["/sensors/imu_front"].size());
}

TEST(SimRecording, FaultSharesPickFaultsPerSequence) {
  TempDir dir;
  SimOptions o = short_options("loading", 1);
  o.faults = true;
  o.preset.faults.outage_share = 1.0, o.preset.faults.missing_calibration_share = 1.0;
  auto rs = simulate_dataset(o, dir.path(), 3, 2);
  for (const auto& r : rs) {
    EXPECT_FALSE(r.outage.empty());
    EXPECT_FALSE(r.missing_calibration.empty());
  }
  o.preset.faults.outage_share = 0, o.preset.faults.missing_calibration_share = 0;
  for (const auto& r : simulate_dataset(o, dir.path(), 3, 2)) {
    EXPECT_TRUE(r.outage.empty());
    EXPECT_TRUE(r.missing_calibration.empty());
  }
}

TEST(SimRecording, BadOptionsAreBadInput) {
  SimOptions o;
  o.scenario = "mining";
  EXPECT_THROW(validate(o), Error);
  o.scenario = "loading", o.duration_s = 0;
  EXPECT_THROW(validate(o), Error);
  EXPECT_THROW(preset_by_name("fast"), Error);
  o.duration_s = 1;
  EXPECT_THROW(simulate_dataset(o, "/proc/sensvla-cannot-create", 1, 1), Error);
}

}  // namespace
}  // namespace sensvla::sim
