// Time-sync rules of SPEC §3 on hand-built recordings: each fault triggers
// exactly the discard reason that names it, on exactly the ticks that need
// the faulty data, and every other tick keeps its baseline decision.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <map>

#include "data/recording.h"
#include "data/sync.h"
#include "data_test_util.h"
#include "test_util.h"

namespace sensvla::data {
namespace {

using testing::Fixture;
using testing::kBaseNs;
using testing::kMs;

std::map<int64_t, Discard> decide(const Fixture& f, const std::string& path, Recording* out = nullptr) {
  testing::write_fixture(path, f);
  Recording r = load_recording(path);
  std::map<int64_t, Discard> m;
  for (const auto& d : sync_ticks(r, DataConfig{})) m[d.t0_ns] = d.reason;
  if (out) *out = std::move(r);
  return m;
}

int count(const std::map<int64_t, Discard>& m, Discard reason) {
  int n = 0;
  for (const auto& [t, r] : m) n += r == reason;
  return n;
}

// Every tick whose decision differs from the baseline got `reason`; returns how many changed.
int changed_to(const std::map<int64_t, Discard>& base, const std::map<int64_t, Discard>& faulty, Discard reason) {
  int changed = 0;
  for (const auto& [t, r] : faulty) {
    auto it = base.find(t);
    if (it == base.end() || it->second == r) continue;
    EXPECT_EQ(discard_name(r), std::string(discard_name(reason))) << "tick " << (t - kBaseNs) / kMs << " ms";
    EXPECT_EQ(it->second, Discard::Kept);
    ++changed;
  }
  return changed;
}

class SyncTest : public ::testing::Test {
 protected:
  void SetUp() override { base_ = decide(Fixture{}, dir_.file("base.mcap")); }
  std::map<int64_t, Discard> with(const Fixture& f) { return decide(f, dir_.file("faulty.mcap")); }
  int64_t at(double s) const { return kBaseNs + static_cast<int64_t>(s * 1e9 + 0.5); }
  testing::TempDir dir_;
  std::map<int64_t, Discard> base_;
};

TEST_F(SyncTest, CleanRecordingKeepsEveryTickAwayFromTheEdges) {
  // 6 s at 25 Hz = 150 ticks; 2 s of history before and a 2 s chunk after
  // leave t0 in [2.00, 3.96] s: 50 ticks.
  ASSERT_EQ(base_.size(), 150u);
  EXPECT_EQ(count(base_, Discard::Kept), 50);
  EXPECT_EQ(count(base_, Discard::SequenceEdge), 100);
  EXPECT_EQ(base_.at(at(2.0)), Discard::Kept);
  EXPECT_EQ(base_.at(at(1.96)), Discard::SequenceEdge);
  EXPECT_EQ(base_.at(at(3.96)), Discard::Kept);
  EXPECT_EQ(base_.at(at(4.0)), Discard::SequenceEdge);
}

TEST_F(SyncTest, MissingExtrinsicsOrCameraInfoIsCalibration) {
  Fixture f;
  f.tf_lidar_rear = false;
  auto m = with(f);
  EXPECT_EQ(count(m, Discard::Calibration), 150);
  Recording r;
  Fixture g;
  g.camera_info_front = false;
  m = decide(g, dir_.file("noinfo.mcap"), &r);
  EXPECT_EQ(count(m, Discard::Calibration), 150);
  EXPECT_NE(r.calibration_problem.find("camera_front/camera_info"), std::string::npos) << r.calibration_problem;
}

TEST_F(SyncTest, StampGoingBackwardsIsCaughtNearItOnly) {
  Fixture f;
  f.restamp = [](const std::string& topic, int i, int64_t stamp) {
    return topic == "/vehicle/odom" && i == 75 ? stamp - 60 * kMs : stamp;  // 3.00 s -> 2.94 s, below 2.96 s
  };
  Recording r;
  auto m = decide(f, dir_.file("back.mcap"), &r);
  ASSERT_EQ(r.backwards.size(), 1u);
  EXPECT_EQ(r.backwards[0].topic, "/vehicle/odom");
  EXPECT_GT(changed_to(base_, m, Discard::TimeBackwards), 0);
  EXPECT_EQ(m.at(at(3.0)), Discard::TimeBackwards);
}

TEST_F(SyncTest, MissingCommandOfChunkOrHistory) {
  Fixture f;
  f.keep = [](const std::string& topic, int i, int64_t) { return !(topic == "/vehicle/command" && i == 80); };
  auto m = with(f);
  EXPECT_EQ(m.size(), 149u);
  EXPECT_GT(changed_to(base_, m, Discard::CommandMissing), 0);
  EXPECT_EQ(m.at(at(3.0)), Discard::CommandMissing);   // chunk step 1 is 3.2 s
  EXPECT_EQ(m.at(at(3.04)), Discard::Kept);            // its steps miss 3.2 s
  EXPECT_EQ(m.at(at(3.4)), Discard::CommandMissing);   // history step at 3.2 s
}

Fixture camera_gap_at(int64_t t0, int64_t age) {
  Fixture f;
  for (int64_t t = t0 - age; t >= kBaseNs; t -= 66 * kMs) f.camera_front_stamps.insert(f.camera_front_stamps.begin(), t);
  for (int64_t t = t0 + 500 * kMs; t < kBaseNs + 6000 * kMs; t += 66 * kMs) f.camera_front_stamps.push_back(t);
  return f;
}

TEST_F(SyncTest, CameraFrame99MsOldIsKeptAnd101MsDropped) {
  const int64_t t0 = at(3.0);
  auto m = with(camera_gap_at(t0, 99 * kMs));
  EXPECT_EQ(m.at(t0), Discard::Kept);
  EXPECT_EQ(m.at(t0 + 40 * kMs), Discard::Camera);  // 139 ms old
  EXPECT_GT(changed_to(base_, m, Discard::Camera), 0);
  m = with(camera_gap_at(t0, 101 * kMs));
  EXPECT_EQ(m.at(t0), Discard::Camera);
  EXPECT_EQ(m.at(t0 - 40 * kMs), Discard::Kept);  // 61 ms old
  EXPECT_GT(changed_to(base_, m, Discard::Camera), 0);
}

TEST_F(SyncTest, FewerThanFourSweepsInTheWindowIsLidar) {
  Fixture f;  // rear sweeps at 25 ms + i * 100 ms; drop those at 3.025 and 3.125 s
  f.keep = [](const std::string& topic, int i, int64_t) {
    return !(topic == "/sensors/lidar_rear/points" && (i == 30 || i == 31));
  };
  auto m = with(f);
  EXPECT_GT(changed_to(base_, m, Discard::Lidar), 0);
  EXPECT_EQ(m.at(at(3.2)), Discard::Lidar);   // (2.7, 3.2]: 2.725, 2.825, 2.925 only
  EXPECT_EQ(m.at(at(3.6)), Discard::Kept);    // (3.1, 3.6]: 3.225 .. 3.525 = 4
  EXPECT_EQ(m.at(at(2.96)), Discard::Kept);   // window ends before the gap
}

TEST_F(SyncTest, ImuOdomOrJointGapIsSensorGap) {
  for (const char* topic : {"/sensors/imu_cab", "/vehicle/odom", "/vehicle/joints"}) {
    SCOPED_TRACE(topic);
    Fixture f;
    const std::string wanted = topic;
    f.keep = [wanted](const std::string& t, int, int64_t stamp) {
      return !(t == wanted && stamp > kBaseNs + 2965 * kMs && stamp < kBaseNs + 3035 * kMs);
    };
    auto m = with(f);
    EXPECT_GT(changed_to(base_, m, Discard::SensorGap), 0);
    EXPECT_EQ(m.at(at(3.0)), Discard::SensorGap);
    EXPECT_EQ(m.at(at(3.04)), Discard::Kept);
  }
}

TEST_F(SyncTest, NonFiniteMessageIsDroppedWithAReportLine) {
  Fixture f;
  f.imu_front_nan_index = 300;  // 3.00 s; the neighbours 10 ms away still satisfy the 20 ms tolerance
  Recording r;
  auto m = decide(f, dir_.file("nan.mcap"), &r);
  ASSERT_EQ(r.problems.size(), 1u);
  EXPECT_NE(r.problems[0].find("/sensors/imu_front"), std::string::npos) << r.problems[0];
  EXPECT_NE(r.problems[0].find("non-finite"), std::string::npos) << r.problems[0];
  EXPECT_EQ(r.imu[0].size(), 599u);
  EXPECT_EQ(m, base_);
}

TEST_F(SyncTest, ReasonsAreCountedInTheDocumentedOrder) {
  // A tick near the start with broken calibration is a calibration discard,
  // not an edge discard: the first failing rule names it.
  Fixture f;
  f.tf_lidar_rear = false;
  auto m = with(f);
  EXPECT_EQ(m.at(at(0.0)), Discard::Calibration);
  EXPECT_EQ(discard_order().front(), Discard::Calibration);
  EXPECT_EQ(discard_order().back(), Discard::SensorGap);
}

}  // namespace
}  // namespace sensvla::data
