// The runtime's observation from live messages against the evaluator's
// from the file (issue 31): equal bit for bit once everything a tick reads
// has arrived; at the true live moment (only messages logged by t0) it
// builds, and s(t0) differs only where the samples after t0 are still in
// flight; startup conditions are refusals with a reason, not exceptions.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "data/assembler.h"
#include "data/live_recording.h"
#include "data/recording.h"
#include "data/sync.h"
#include "data/live_replay.h"
#include "policy/live_observation.h"
#include "policy/observation.h"
#include "sim/simulator.h"
#include "test_util.h"

namespace sensvla::policy {
namespace {

constexpr int64_t kMs = 1'000'000;
// Everything a tick reads is logged by t0 + 200 ms (the sweep that started
// just before t0 is logged when it ends, 100 ms later, plus latency).
constexpr uint64_t kSettle = 200 * kMs;
const ViewSize kViews{64, 48};  // a checkpoint trained on resized views

struct Simulated {
  testing::TempDir dir;
  std::string path;
  std::shared_ptr<const data::Recording> file;
  std::vector<int64_t> kept;
  std::vector<testing::LoggedMessage> messages;
};

std::unique_ptr<Simulated> simulate(uint64_t seed) {
  auto s = std::make_unique<Simulated>();
  sim::SimOptions o;
  o.scenario = "loading";
  o.duration_s = 6;
  o.seed = seed;
  o.write_bev = false;
  s->path = sim::simulate_sequence(o, 0, s->dir.file("seq.mcap")).path;
  s->file = std::make_shared<const data::Recording>(data::load_recording(s->path));
  for (const auto& d : data::sync_ticks(*s->file, DataConfig{}))
    if (d.reason == data::Discard::Kept) s->kept.push_back(d.t0_ns);
  s->messages = testing::read_messages(s->path);
  return s;
}

// What the evaluator feeds a checkpoint at t0.
Observation from_file(data::SampleAssembler& assembler, int64_t t0) {
  data::Sample sample;
  assembler.assemble(t0, &sample);
  prepare_views(sample, kViews);
  return observation_from_sample(sample);
}

void expect_same_image(const std::optional<RgbImage>& a, const std::optional<RgbImage>& b, const char* which) {
  ASSERT_EQ(a.has_value(), b.has_value()) << which;
  if (!a) return;
  EXPECT_EQ(a->width, b->width) << which;
  EXPECT_EQ(a->height, b->height) << which;
  EXPECT_TRUE(a->pixels == b->pixels) << which;
}

TEST(LiveObservation, EqualsTheEvaluatorsObservationBitForBitWhilePruning) {
  const auto s = simulate(11);
  ASSERT_GE(s->kept.size(), 30u);
  const DataConfig config;
  data::SampleAssembler file(s->file, config);
  data::LiveRecording live(s->file->name, s->file->task_group);
  LiveObservationBuilder builder(config, kViews, /*with_lidar=*/true);
  size_t next = 0;
  for (int64_t t0 : s->kept) {
    testing::replay_until(s->messages, static_cast<uint64_t>(t0) + kSettle, &next, &live);
    live.prune(data::LiveRecording::horizon(config, t0));
    Observation got;
    std::string why;
    ASSERT_TRUE(builder.build(live, t0, &got, &why)) << why;
    EXPECT_TRUE(why.empty());
    const Observation want = from_file(file, t0);
    SCOPED_TRACE("t0 " + std::to_string(t0));
    expect_same_image(got.front, want.front, "front");
    expect_same_image(got.rear, want.rear, "rear");
    ASSERT_EQ(got.front->width, kViews.width);
    EXPECT_TRUE(got.points == want.points);
    EXPECT_TRUE(got.state == want.state);
    EXPECT_TRUE(got.history == want.history);
    EXPECT_EQ(got.prompt, want.prompt);
    EXPECT_FALSE(want.prompt.empty());
  }
}

// The sample of `stamp` in `s` (stamps are unique per stream here).
template <class T>
const T& at_stamp(const data::Series<T>& s, int64_t stamp) {
  const int64_t i = data::last_at_or_before(s.stamps, stamp);
  EXPECT_TRUE(i >= 0 && s.stamps[static_cast<size_t>(i)] == stamp);
  return s.values[static_cast<size_t>(std::max<int64_t>(i, 0))];
}

// At t0 itself the odometry sample after t0 and the IMU sample nearest t0
// may still be in flight: s(t0) then takes vx/yaw_rate from the newest
// odometry sample (clamped, not interpolated) and each IMU's nearest
// arrived sample. Everything else the past decides, so the history and the
// prompt are the file's bit for bit.
TEST(LiveObservation, AtTheLiveMomentOnlyTheSamplesInFlightDiffer) {
  const auto s = simulate(12);
  ASSERT_GE(s->kept.size(), 30u);
  const DataConfig config;
  data::SampleAssembler file(s->file, config);
  data::LiveRecording live(s->file->name, s->file->task_group);
  LiveObservationBuilder builder(config, kViews, true);
  size_t next = 0, clamped = 0;
  for (int64_t t0 : s->kept) {
    testing::replay_until(s->messages, static_cast<uint64_t>(t0), &next, &live);
    live.prune(data::LiveRecording::horizon(config, t0));
    Observation got;
    std::string why;
    ASSERT_TRUE(builder.build(live, t0, &got, &why)) << why;
    const Observation want = from_file(file, t0);
    SCOPED_TRACE("t0 " + std::to_string(t0));
    EXPECT_TRUE(got.history == want.history);
    EXPECT_EQ(got.prompt, want.prompt);
    ASSERT_TRUE(got.front && got.rear);
    EXPECT_EQ(got.rear->height, kViews.height);
    ASSERT_GT(got.points.size(), 0u);
    for (size_t k = 4; k < got.points.size(); k += 5) EXPECT_GE(got.points[k], 0.f);
    const data::Recording& r = live.recording();
    const auto& odom = r.odom;
    if (odom.stamps.back() < t0) {
      ++clamped;
      EXPECT_EQ(got.state[0], static_cast<float>(odom.values.back().vx));
      EXPECT_EQ(got.state[1], static_cast<float>(odom.values.back().yaw_rate));
      const auto& after = s->file->odom.values[static_cast<size_t>(data::last_at_or_before(s->file->odom.stamps, t0) + 1)];
      EXPECT_LE(std::abs(got.state[0] - want.state[0]), std::abs(after.vx - odom.values.back().vx) + 1e-6);
    } else {
      EXPECT_EQ(got.state[0], want.state[0]);
    }
    for (int i = 0; i < data::Topics::kImus; ++i) {
      const int64_t stamp = r.imu[i].stamps[static_cast<size_t>(data::nearest(r.imu[i].stamps, t0))];
      const data::ImuValue& v = at_stamp(s->file->imu[i], stamp);
      EXPECT_EQ(got.state[2 + 6 * i], static_cast<float>(v.accel[0])) << "imu " << i;
      EXPECT_EQ(got.state[5 + 6 * i + 2], static_cast<float>(v.gyro[2])) << "imu " << i;
    }
  }
  // With 2 ms of odometry latency on a 40 ms grid, most ticks lack the bracket.
  EXPECT_GT(clamped, s->kept.size() / 2);
}

TEST(LiveObservation, StartupConditionsAreRefusalsWithTheirReason) {
  const auto s = simulate(13);
  const DataConfig config;
  LiveObservationBuilder builder(config, kViews, true);
  data::LiveRecording live(s->file->name);
  Observation out;
  out.prompt = "untouched";
  std::string why;
  const int64_t start = s->file->command.stamps.front();
  EXPECT_FALSE(builder.build(live, start, &out, &why));
  EXPECT_NE(why.find(": camera: no frame yet on /sensors/camera_front/image/compressed"), std::string::npos) << why;
  size_t next = 0;
  const int64_t t1 = start + 1000 * kMs;  // 1 s in: half the history
  testing::replay_until(s->messages, static_cast<uint64_t>(t1), &next, &live);
  EXPECT_FALSE(builder.build(live, t1, &out, &why));
  EXPECT_NE(why.find("sensor_gap: no /sensors/imu_front sample within 20 ms of the history tick t0 - 2000 ms"),
            std::string::npos)
      << why;
  EXPECT_EQ(out.prompt, "untouched");
  // A recording whose lidar_front never spoke: no cloud frame with lidar,
  // fine without.
  data::LiveRecording no_front(s->file->name);
  for (const auto& m : s->messages)
    if (m.topic != data::Topics::lidar[0]) no_front.add(m.topic, m.log_time, m.bytes);
  const int64_t t0 = s->kept.at(s->kept.size() / 2);
  EXPECT_FALSE(builder.build(no_front, t0, &out, &why));
  EXPECT_NE(why.find("lidar: no message yet on /sensors/lidar_front/points"), std::string::npos) << why;
  LiveObservationBuilder without_lidar(config, kViews, false);
  EXPECT_TRUE(without_lidar.build(no_front, t0, &out, &why)) << why;
  EXPECT_TRUE(out.points.empty());
  // A stale odometry stream (nothing logged for 100 ms before t0; the
  // history tick 200 ms back still has its samples) is a sensor gap at t0.
  data::LiveRecording stale(s->file->name);
  for (const auto& m : s->messages)
    if (m.log_time <= static_cast<uint64_t>(t0) && !(m.topic == data::Topics::odom && m.log_time + 100 * kMs > static_cast<uint64_t>(t0)))
      stale.add(m.topic, m.log_time, m.bytes);
  EXPECT_FALSE(builder.build(stale, t0, &out, &why));
  EXPECT_NE(why.find("sensor_gap: no /vehicle/odom sample at most 60 ms before t0"), std::string::npos) << why;
}

}  // namespace
}  // namespace sensvla::policy
