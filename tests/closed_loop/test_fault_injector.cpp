// Fault injection on real encoded messages: each kind does what SPEC §10
// says to the payload the runtime receives, and the summaries the watchdog
// gets change accordingly.
#include <gtest/gtest.h>

#include <cmath>

#include "closed_loop/fault_injector.h"
#include "closed_loop/stream_messages.h"
#include "core/error.h"
#include "io/image_codec.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"

namespace sensvla::loop {
namespace {

constexpr int64_t kStart = 1'700'000'000'000'000'000;
constexpr int64_t kS = 1'000'000'000;

io::msg::Header header(int64_t ns, const char* frame) { return {io::time_from_ns(static_cast<uint64_t>(ns)), frame}; }

Payload imu_payload(int64_t stamp, double gyro_z) {
  io::msg::Imu m;
  m.header = header(stamp, "imu_cab");
  m.angular_velocity.z = gyro_z;
  m.linear_acceleration.z = 9.81;
  m.orientation.w = 1;
  return std::make_shared<const std::vector<uint8_t>>(io::encode(m));
}

Payload camera_payload(int64_t stamp, uint8_t level) {
  std::vector<uint8_t> rgb(64 * 48 * 3);
  for (size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<uint8_t>(level + (i * 7) % 50);
  io::msg::CompressedImage m;
  m.header = header(stamp, "camera_front");
  m.format = "jpeg";
  m.data = io::encode_jpeg(rgb.data(), 64, 48);
  return std::make_shared<const std::vector<uint8_t>>(io::encode(m));
}

Payload lidar_payload(int64_t stamp, int n) {
  auto cloud = io::make_point_cloud({{"x"}, {"y"}, {"z"}, {"intensity"}, {"t"}}, static_cast<uint32_t>(n));
  cloud.header = header(stamp, "lidar_front");
  for (int i = 0; i < n; ++i) io::set_point_field(cloud, i, 0, 1.0 + i), io::set_point_field(cloud, i, 1, 0.5);
  return std::make_shared<const std::vector<uint8_t>>(io::encode(cloud));
}

std::vector<WireMessage> run(FaultInjector& f, const char* topic, std::function<Payload(int64_t)> make, int count,
                             int64_t period) {
  std::vector<WireMessage> out;
  for (int i = 0; i < count; ++i) {
    const int64_t t = kStart + i * period;
    f.push({topic, t, t + 5'000'000, make(t)});
    f.release(t + 5'000'000, &out);
  }
  f.release(kStart + 1000 * kS, &out);
  return out;
}

TEST(FaultInjector, NoFaultsPassesEverythingInArrivalOrder) {
  FaultInjector f(runtime::FaultPlan{}, kStart);
  f.push({"/sensors/imu_cab", kStart + 20, kStart + 90, imu_payload(kStart + 20, 0)});
  f.push({"/sensors/imu_cab", kStart + 10, kStart + 50, imu_payload(kStart + 10, 0)});
  f.push({"/task/prompt", 0, kStart + 60, std::make_shared<const std::vector<uint8_t>>(io::encode(io::msg::String{"x"}))});
  std::vector<WireMessage> out;
  f.release(kStart + 55, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].stamp_ns, kStart + 10);
  f.release(kStart + 100, &out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[1].topic, "/task/prompt");
}

TEST(FaultInjector, DropRemovesTheWindowOnly) {
  FaultInjector f(runtime::FaultPlan::parse("imu_cab:drop@1-2"), kStart);
  const auto out = run(f, "/sensors/imu_cab", [](int64_t t) { return imu_payload(t, 0.1); }, 300, kS / 100);
  EXPECT_EQ(out.size(), 200u);  // [1, 2) s of 100 Hz removed
  EXPECT_EQ(f.counters().dropped, 100);
  for (const auto& m : out) EXPECT_FALSE(m.stamp_ns - kStart >= kS && m.stamp_ns - kStart < 2 * kS);
}

TEST(FaultInjector, FreezeRepeatsTheLastHealthyPayloadWithNewStamps) {
  FaultInjector f(runtime::FaultPlan::parse("imu_cab:freeze@0.5"), kStart);
  int i = 0;
  const auto out = run(f, "/sensors/imu_cab", [&](int64_t t) { return imu_payload(t, 0.01 * i++); }, 100, kS / 100);
  ASSERT_EQ(out.size(), 100u);
  MessageSummarizer s;
  const auto healthy = s.summarize(runtime::StreamId::ImuCab, out[49].data->data(), out[49].data->size()).summary;
  for (int k = 50; k < 100; ++k) {
    const auto m = io::decode<io::msg::Imu>(out[k].data->data(), out[k].data->size());
    EXPECT_EQ(static_cast<int64_t>(io::time_to_ns(m.header.stamp)), out[k].stamp_ns);  // stamps go on
    EXPECT_NEAR(m.angular_velocity.z, 0.49, 1e-12);                                     // content frozen
    const auto frozen = s.summarize(runtime::StreamId::ImuCab, out[k].data->data(), out[k].data->size()).summary;
    EXPECT_EQ(frozen.content_hash, healthy.content_hash);
  }
}

TEST(FaultInjector, BlackFramesAreBlackForTheWatchdog) {
  FaultInjector f(runtime::FaultPlan::parse("cameras:black@0"), kStart);
  const auto out = run(f, "/sensors/camera_front/image/compressed", [](int64_t t) { return camera_payload(t, 100); }, 3, kS / 10);
  ASSERT_EQ(out.size(), 3u);
  MessageSummarizer s;
  for (const auto& m : out) {
    const auto r = s.summarize(runtime::StreamId::CameraFront, m.data->data(), m.data->size());
    EXPECT_TRUE(r.decoded);
    EXPECT_TRUE(r.summary.black);
    EXPECT_EQ(r.summary.stamp_ns, m.stamp_ns);
  }
  // The healthy frame is not black.
  const Payload p = camera_payload(kStart, 100);
  EXPECT_FALSE(s.summarize(runtime::StreamId::CameraFront, p->data(), p->size()).summary.black);
}

TEST(FaultInjector, SparseKeepsFivePercentOfThePoints) {
  FaultInjector f(runtime::FaultPlan::parse("lidars:sparse@0"), kStart);
  const auto out = run(f, "/sensors/lidar_front/points", [](int64_t t) { return lidar_payload(t, 1000); }, 2, kS / 10);
  ASSERT_EQ(out.size(), 2u);
  MessageSummarizer s;
  EXPECT_EQ(s.summarize(runtime::StreamId::LidarFront, out[0].data->data(), out[0].data->size()).summary.points, 50);
}

TEST(FaultInjector, NanPoisonsTheNumericFields) {
  FaultInjector f(runtime::FaultPlan::parse("imu_cab:nan@0"), kStart);
  const auto out = run(f, "/sensors/imu_cab", [](int64_t t) { return imu_payload(t, 0.1); }, 2, kS / 100);
  MessageSummarizer s;
  EXPECT_FALSE(s.summarize(runtime::StreamId::ImuCab, out[0].data->data(), out[0].data->size()).summary.finite);
}

TEST(FaultInjector, DelayShiftsArrivalNotStamp) {
  FaultInjector f(runtime::FaultPlan::parse("imu_cab:delay:150@0"), kStart);
  f.push({"/sensors/imu_cab", kStart, kStart + 1'000'000, imu_payload(kStart, 0)});
  std::vector<WireMessage> out;
  f.release(kStart + 150'000'000, &out);
  EXPECT_TRUE(out.empty());
  f.release(kStart + 151'000'000, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].stamp_ns, kStart);
  EXPECT_EQ(out[0].arrival_ns, kStart + 151'000'000);
}

TEST(StreamMessages, TopicsMapToStreamsAndBack) {
  for (runtime::StreamId s : runtime::kAllStreams) EXPECT_EQ(stream_of_topic(topic_of_stream(s)), s);
  EXPECT_FALSE(stream_of_topic("/task/prompt").has_value());
  EXPECT_EQ(stream_of_topic("/sensors/camera_rear/image"), runtime::StreamId::CameraRear);
}

TEST(StreamMessages, UndecodablePayloadIsInvalidNotThrown) {
  MessageSummarizer s;
  const std::vector<uint8_t> junk = {0, 1, 0, 0, 1, 2, 3};
  for (runtime::StreamId id : runtime::kAllStreams) {
    const auto r = s.summarize(id, junk.data(), junk.size());
    EXPECT_FALSE(r.decoded);
    EXPECT_FALSE(r.summary.finite);
    EXPECT_FALSE(r.error.empty());
  }
}

TEST(StreamMessages, WithStampRewritesTheHeader) {
  const Payload p = imu_payload(kStart, 0.3);
  const auto q = with_stamp(*p, kStart + 123456789);
  const auto m = io::decode<io::msg::Imu>(q.data(), q.size());
  EXPECT_EQ(static_cast<int64_t>(io::time_to_ns(m.header.stamp)), kStart + 123456789);
  EXPECT_NEAR(m.angular_velocity.z, 0.3, 0);
  EXPECT_THROW(with_stamp({0, 1, 0}, 0), Error);
}

}  // namespace
}  // namespace sensvla::loop
