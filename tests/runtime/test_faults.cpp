// Fault specs (SPEC §10, runtime/faults.h): every target and kind, the
// active-fault query at the interval ends, and malformed specs, each a
// one-line BadInput naming the item and what was expected.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "core/error.h"
#include "runtime/faults.h"

namespace sensvla::runtime {
namespace {

constexpr int64_t kS = 1'000'000'000;

TEST(Faults, ParsesEveryTargetAndKind) {
  const FaultPlan plan = FaultPlan::parse(
      "cameras:black@10-20, odom:delay:150@30,lidar_rear:sparse@0.5-1.25,camera_front:freeze@2,lidars:drop@3-4,"
      "imu_front:nan@1,imu_rear:drop@1,imu_cab:freeze@1,joints:nan@7.5-8,camera_rear:drop@0,lidar_front:delay:20.5@1");
  ASSERT_EQ(plan.faults().size(), 11u);
  const Fault& cams = plan.faults()[0];
  EXPECT_EQ(cams.target, "cameras");
  EXPECT_EQ(cams.kind, FaultKind::Black);
  EXPECT_TRUE(cams.covers(StreamId::CameraFront));
  EXPECT_TRUE(cams.covers(StreamId::CameraRear));
  EXPECT_FALSE(cams.covers(StreamId::LidarFront));
  EXPECT_EQ(cams.start_ns, 10 * kS);
  EXPECT_EQ(cams.end_ns, 20 * kS);
  const Fault& delay = plan.faults()[1];
  EXPECT_EQ(delay.kind, FaultKind::Delay);
  EXPECT_EQ(delay.delay_ns, 150'000'000);
  EXPECT_EQ(delay.end_ns, kForeverNs);
  EXPECT_EQ(plan.faults()[2].start_ns, 500'000'000);
  EXPECT_EQ(plan.faults()[2].end_ns, 1'250'000'000);
  EXPECT_TRUE(plan.faults()[4].covers(StreamId::LidarFront));
  EXPECT_TRUE(plan.faults()[4].covers(StreamId::LidarRear));
  EXPECT_EQ(plan.faults()[10].delay_ns, 20'500'000);
  EXPECT_EQ(plan.spec().substr(0, 7), "cameras");
}

TEST(Faults, EmptySpecMeansNoFaults) {
  EXPECT_TRUE(FaultPlan::parse("").empty());
  EXPECT_TRUE(FaultPlan::parse("  ").empty());
  EXPECT_FALSE(FaultPlan().active(StreamId::Odom, 0).any());
}

TEST(Faults, ActiveOnHalfOpenIntervals) {
  const FaultPlan plan = FaultPlan::parse("camera_front:black@10-20,cameras:drop@15,camera_front:delay:80@12-13,"
                                          "camera_front:delay:200@12.5-14");
  auto at = [&](StreamId s, double t) { return plan.active(s, static_cast<int64_t>(t * 1e9)); };
  EXPECT_FALSE(at(StreamId::CameraFront, 9.999).any());
  EXPECT_TRUE(at(StreamId::CameraFront, 10).has(FaultKind::Black));
  EXPECT_TRUE(at(StreamId::CameraFront, 19.999).has(FaultKind::Black));
  EXPECT_FALSE(at(StreamId::CameraFront, 20).has(FaultKind::Black));
  EXPECT_FALSE(at(StreamId::CameraRear, 12).any());
  // END omitted: to the end of the episode.
  EXPECT_TRUE(at(StreamId::CameraRear, 15).has(FaultKind::Drop));
  EXPECT_TRUE(at(StreamId::CameraRear, 1e6).has(FaultKind::Drop));
  // Overlapping kinds are all reported; the largest delay wins.
  const ActiveFaults both = at(StreamId::CameraFront, 16);
  EXPECT_TRUE(both.has(FaultKind::Black) && both.has(FaultKind::Drop));
  EXPECT_FALSE(both.has(FaultKind::Freeze));
  EXPECT_EQ(at(StreamId::CameraFront, 12.2).delay_ns, 80'000'000);
  EXPECT_EQ(at(StreamId::CameraFront, 12.7).delay_ns, 200'000'000);
  EXPECT_EQ(at(StreamId::CameraFront, 13.5).delay_ns, 200'000'000);
  EXPECT_EQ(at(StreamId::CameraFront, 14).delay_ns, 0);
  EXPECT_FALSE(at(StreamId::LidarFront, 16).any());
}

// The spec and a piece of the one-line message it must produce.
struct Malformed {
  const char* spec;
  const char* message;
};

TEST(Faults, MalformedSpecsAreOneLineBadInput) {
  const std::vector<Malformed> cases = {
      {"cameras", "item 1 'cameras' lacks ':KIND' (expected TARGET:KIND@START[-END])"},
      {"cameras:black", "item 1 'cameras:black' lacks '@START'"},
      {"odom@3:drop", "lacks '@START'"},
      {"odom:drop@1@2", "more than one '@'"},
      {"camera:drop@1", "unknown target 'camera' (expected one of camera_front, camera_rear, cameras, lidar_front"},
      {"lidar_front:black@1",
       "kind 'black', which does not apply to lidar_front (expected drop, freeze, sparse or delay:MS)"},
      {"odom:sparse@1", "which does not apply to odom (expected drop, freeze, nan or delay:MS)"},
      {"camera_rear:nan@1", "which does not apply to camera_rear (expected drop, freeze, black or delay:MS)"},
      {"cameras:sparse@1", "does not apply to cameras"},
      {"lidars:nan@1", "does not apply to lidars"},
      {"imu_cab:jam@1", "unknown kind 'jam' (expected drop, freeze, nan or delay:MS for imu_cab)"},
      {"odom:DROP@1", "unknown kind 'DROP'"},
      {"odom:delay@1", "delay 'delay' (expected delay:MS with MS a positive number of milliseconds"},
      {"odom:delay:@1", "delay 'delay:'"},
      {"odom:delay:0@1", "delay 'delay:0'"},
      {"odom:delay:-5@1", "delay 'delay:-5'"},
      {"odom:delay:nan@1", "delay 'delay:nan'"},
      {"odom:delay:1e3@1", "delay 'delay:1e3'"},
      {"odom:drop@", "START '' (expected a non-negative number of seconds"},
      {"odom:drop@x", "START 'x'"},
      {"odom:drop@-1", "START ''"},
      {"odom:drop@+1", "START '+1'"},
      {"odom:drop@nan", "START 'nan'"},
      {"odom:drop@inf", "START 'inf'"},
      {"odom:drop@1e3", "START '1e3'"},
      {"odom:drop@1..2", "START '1..2'"},
      {"odom:drop@0x10", "START '0x10'"},
      {"odom:drop@1-", "END ''"},
      {"odom:drop@1-2-3", "END '2-3'"},
      {"odom:drop@5-5", "END 5 not after START 5 (expected START < END)"},
      {"odom:drop@5-3", "END 3 not after START 5"},
      {"odom:drop@ 1", "START ' 1'"},
      {"joints:drop@1,,odom:drop@2", "item 2 is empty"},
      {"joints:drop@1,", "item 2 is empty"},
      {",joints:drop@1", "item 1 is empty"},
      {"joints:drop@1,odom:bad@2", "item 2 'odom:bad@2' has unknown kind 'bad'"},
  };
  for (const Malformed& c : cases) {
    SCOPED_TRACE(c.spec);
    try {
      (void)FaultPlan::parse(c.spec);
      ADD_FAILURE() << "accepted";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_EQ(e.kind(), Error::Kind::BadInput);
      EXPECT_EQ(e.exit_code(), 2);
      EXPECT_EQ(what.rfind("--faults: item ", 0), 0u) << what;
      EXPECT_NE(what.find(c.message), std::string::npos) << what;
      EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    }
  }
}

TEST(Faults, NumbersThatOverflowAreRejected) {
  const std::string huge(400, '9');
  EXPECT_THROW(FaultPlan::parse("odom:drop@" + huge), Error);      // not finite as a double
  EXPECT_THROW(FaultPlan::parse("odom:drop@10000000000"), Error);  // ns beyond int64
  EXPECT_THROW(FaultPlan::parse("odom:delay:" + huge + "@1"), Error);
  EXPECT_NO_THROW(FaultPlan::parse("odom:drop@86400-172800.25"));
}

TEST(Faults, MessagesStartWithTheCallersName) {
  try {
    (void)FaultPlan::parse("odom:drop", "drive --faults");
    ADD_FAILURE() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("drive --faults: item 1 'odom:drop'", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace sensvla::runtime
