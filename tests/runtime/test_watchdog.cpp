// Stream health and modes (SPEC §10, runtime/watchdog.h).
//
// The fault tests run every stream at its SPEC §2 rate for 12 s in 1 ms
// steps, inject a --faults spec into the summaries the way the closed-loop
// harness will into messages (drop, freeze = the last message again with a
// new stamp, black, sparse = 5 % of the points, nan, delay = arrival MS
// late), tick the watchdog every 40 ms, and judge each stream by the SPEC's
// rules on their own (newest stamp age against the limit, the newest
// message black / non-finite / under 10 % of the nominal 20000 points / the
// 3rd identical content in a row). From that judgement come the instant a
// limit is crossed and the last tick a cause is seen; the watchdog must
// switch within 2 ticks of the first and leave exactly 25 ticks after the
// second.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <deque>
#include <string>
#include <vector>

#include "core/splitmix.h"
#include "runtime/faults.h"
#include "runtime/watchdog.h"

namespace sensvla::runtime {
namespace {

constexpr int64_t kMs = 1'000'000;
constexpr int64_t kTickMs = 40;
constexpr double kNominalPoints = 20000;

bool is_stop(Mode m) { return m == Mode::Stopping || m == Mode::Stopped; }

struct Trace {
  std::vector<Mode> modes;                       // per tick k, at k * 40 ms
  std::vector<std::string> reasons;
  std::vector<std::array<bool, kStreamCount>> bad;  // the test's own judgement at each tick
  std::array<int64_t, kStreamCount> first_bad_ms;   // first ms after startup (>= 1 s) a stream is bad; -1 none
};

class StreamRig {
 public:
  StreamRig(FaultPlan plan, WatchdogConfig config, double cruise_vx = 2.0)
      : plan_(std::move(plan)), config_(config), watchdog_(config), cruise_vx_(cruise_vx) {}

  Trace run(int64_t end_ms) {
    Trace trace;
    trace.first_bad_ms.fill(-1);
    for (int64_t t = 0; t <= end_ms; ++t) {
      for (StreamId s : kAllStreams) {
        if (t == next_ms(s)) generate(s, t);
      }
      deliver(t);
      std::array<bool, kStreamCount> bad{};
      for (StreamId s : kAllStreams) {
        bad[stream_index(s)] = judge(s, t);
        if (bad[stream_index(s)] && t >= 1000 && trace.first_bad_ms[stream_index(s)] < 0) {
          trace.first_bad_ms[stream_index(s)] = t;
        }
      }
      if (t % kTickMs != 0) continue;
      const Mode m = watchdog_.update(t * kMs, -1, vx_);
      trace.modes.push_back(m);
      trace.reasons.emplace_back(watchdog_.reason());
      trace.bad.push_back(bad);
      // A machine that follows the runtime: cruising unless stopping (1.5 m/s^2).
      vx_ = is_stop(m) ? std::max(0.0, vx_ - 1.5 * 0.04) : cruise_vx_;
    }
    return trace;
  }

  Watchdog& watchdog() { return watchdog_; }

 private:
  struct Sent {
    int64_t arrival_ms;
    MessageSummary m;
  };
  struct Judge {
    bool has = false;
    int64_t newest_ms = 0;
    bool invalid = false;
    uint64_t last_hash = 0;
    int run = 0;
  };

  // Acquisition time of message k of a stream, ms (SPEC §2 rates, small offsets).
  static int64_t message_ms(StreamId s, int64_t k) {
    switch (stream_kind(s)) {
      case StreamKind::Camera: return (s == StreamId::CameraFront ? 3 : 11) + (k * 200) / 3;  // 15 Hz
      case StreamKind::Lidar: return (s == StreamId::LidarFront ? 7 : 57) + k * 100;         // 10 Hz
      case StreamKind::Imu: return 1 + stream_index(s) - stream_index(StreamId::ImuFront) + k * 10;  // 100 Hz
      case StreamKind::Odom: return 5 + k * 40;                                              // 25 Hz
      case StreamKind::Joints: return 9 + k * 40;
    }
    return 0;
  }
  int64_t next_ms(StreamId s) const { return message_ms(s, count_[stream_index(s)]); }

  void generate(StreamId s, int64_t t) {
    ++count_[stream_index(s)];
    const ActiveFaults f = plan_.active(s, t * kMs);
    if (f.has(FaultKind::Drop)) return;
    MessageSummary m;
    if (f.has(FaultKind::Freeze) && has_last_[stream_index(s)]) {
      m = last_[stream_index(s)];
    } else {
      m.stream = s;
      const uint64_t content = splitmix64(++seq_);
      const bool moving = std::abs(vx_) >= 0.05;
      switch (stream_kind(s)) {
        case StreamKind::Camera: m.content_hash = content | 1; break;
        case StreamKind::Lidar:
          m.content_hash = content | 1;
          m.points = static_cast<int64_t>(kNominalPoints) + static_cast<int64_t>(seq_ % 100);
          break;
        case StreamKind::Imu: m.content_hash = content | 1; break;
        case StreamKind::Odom:
          m.content_hash = moving ? content | 1 : 0;
          m.vx = vx_;
          break;
        case StreamKind::Joints: m.content_hash = moving ? content | 1 : 0; break;
      }
      if (f.has(FaultKind::Black)) m.black = true;
      if (f.has(FaultKind::Sparse)) m.points = m.points / 20;
      if (f.has(FaultKind::Nan)) m.finite = false;
      if (!f.has(FaultKind::Freeze)) {
        last_[stream_index(s)] = m;
        has_last_[stream_index(s)] = true;
      }
    }
    m.stamp_ns = t * kMs;
    queue_.push_back({t + f.delay_ns / kMs, m});
  }

  void deliver(int64_t t) {
    // Arrival order; messages of one stream keep their order within a delay.
    std::stable_sort(queue_.begin(), queue_.end(),
                     [](const Sent& a, const Sent& b) { return a.arrival_ms < b.arrival_ms; });
    while (!queue_.empty() && queue_.front().arrival_ms <= t) {
      const MessageSummary m = queue_.front().m;
      queue_.pop_front();
      watchdog_.on_message(m);
      Judge& j = judge_[stream_index(m.stream)];
      j.newest_ms = j.has ? std::max(j.newest_ms, m.stamp_ns / kMs) : m.stamp_ns / kMs;
      j.has = true;
      j.run = m.content_hash == 0 ? 0 : (m.content_hash == j.last_hash ? j.run + 1 : 1);
      j.last_hash = m.content_hash;
      j.invalid = !m.finite || m.black || j.run >= 3 || (m.points >= 0 && m.points < 0.1 * kNominalPoints);
    }
  }

  bool judge(StreamId s, int64_t t) const {
    const Judge& j = judge_[stream_index(s)];
    return !j.has || t - j.newest_ms > config_.stale_ns[stream_index(s)] / kMs || j.invalid;
  }

  FaultPlan plan_;
  WatchdogConfig config_;
  Watchdog watchdog_;
  double cruise_vx_, vx_ = 0;
  std::array<int64_t, kStreamCount> count_{};
  std::array<MessageSummary, kStreamCount> last_{};
  std::array<bool, kStreamCount> has_last_{};
  std::array<Judge, kStreamCount> judge_{};
  std::deque<Sent> queue_;
  uint64_t seq_ = 0;
};

struct FaultCase {
  const char* spec;
  Mode expected;  // Stopping: then stopped once still
};

class FaultModes : public ::testing::TestWithParam<FaultCase> {};

TEST_P(FaultModes, SwitchWithinTwoTicksAndBackAfterTwentyFiveClearTicks) {
  const FaultCase& c = GetParam();
  const FaultPlan plan = FaultPlan::parse(c.spec);
  StreamRig rig(plan, WatchdogConfig{});
  const Trace trace = rig.run(12'000);
  const int ticks = static_cast<int>(trace.modes.size());

  // The faulted streams: the crossing is the earliest among them, the
  // recovery the last tick any of them is bad.
  int64_t crossing_ms = -1;
  int last_bad = -1;
  for (StreamId s : kAllStreams) {
    if (!plan.faults()[0].covers(s)) continue;
    const int64_t first = trace.first_bad_ms[stream_index(s)];
    ASSERT_GE(first, 5000) << stream_name(s) << " bad before its fault";
    crossing_ms = crossing_ms < 0 ? first : std::min(crossing_ms, first);
    for (int k = 0; k < ticks; ++k) {
      if (trace.bad[static_cast<size_t>(k)][stream_index(s)]) last_bad = std::max(last_bad, k);
    }
  }
  ASSERT_GT(crossing_ms, 0);
  ASSERT_LT(last_bad + 30, ticks);

  // Healthy from startup until the crossing.
  int first_nominal = -1;
  for (int k = 0; k < ticks && first_nominal < 0; ++k) {
    if (trace.modes[static_cast<size_t>(k)] == Mode::Nominal) first_nominal = k;
  }
  ASSERT_GE(first_nominal, 25);
  ASSERT_LT(first_nominal, 30);
  int switched = -1;
  for (int k = first_nominal; k < ticks && switched < 0; ++k) {
    if (trace.modes[static_cast<size_t>(k)] != Mode::Nominal) switched = k;
  }
  ASSERT_GE(switched, 0) << "never left nominal";
  const int64_t switch_ms = switched * kTickMs;
  EXPECT_GE(switch_ms, crossing_ms) << "switched before the limit was crossed";
  EXPECT_LE(switch_ms - crossing_ms, 2 * kTickMs) << "crossed at " << crossing_ms << " ms";
  EXPECT_EQ(trace.modes[static_cast<size_t>(switched)], c.expected) << trace.reasons[static_cast<size_t>(switched)];

  // The reason names the stream.
  const std::string target = plan.faults()[0].target;
  const std::string& reason = trace.reasons[static_cast<size_t>(switched)];
  const std::string first_stream = target == "cameras" ? "camera_front" : target == "lidars" ? "lidar_front" : target;
  EXPECT_NE(reason.find(first_stream + ": "), std::string::npos) << reason;

  // Held until exactly 25 ticks after the last bad tick, then nominal.
  std::vector<Mode> sequence;
  for (int k = first_nominal; k < ticks; ++k) {
    const Mode m = trace.modes[static_cast<size_t>(k)];
    if (sequence.empty() || sequence.back() != m) sequence.push_back(m);
  }
  EXPECT_NE(trace.modes[static_cast<size_t>(last_bad + 24)], Mode::Nominal);
  EXPECT_EQ(trace.modes[static_cast<size_t>(last_bad + 25)], Mode::Nominal)
      << trace.reasons[static_cast<size_t>(last_bad + 25)];
  if (c.expected == Mode::Stopping) {
    EXPECT_EQ(sequence, (std::vector<Mode>{Mode::Nominal, Mode::Stopping, Mode::Stopped, Mode::Nominal}));
  } else {
    EXPECT_EQ(sequence, (std::vector<Mode>{Mode::Nominal, c.expected, Mode::Nominal}));
  }
}

INSTANTIATE_TEST_SUITE_P(
    EveryKind, FaultModes,
    ::testing::Values(FaultCase{"camera_front:drop@5-8", Mode::NoCamera},
                      FaultCase{"camera_rear:freeze@5-8", Mode::NoCamera},
                      FaultCase{"cameras:black@5-8", Mode::NoCamera},
                      FaultCase{"camera_front:delay:400@5-8", Mode::NoCamera},
                      FaultCase{"lidar_front:drop@5-8", Mode::NoLidar},
                      FaultCase{"lidar_rear:freeze@5-8", Mode::NoLidar},
                      FaultCase{"lidars:sparse@5-8", Mode::NoLidar},
                      FaultCase{"lidar_front:delay:500@5-8", Mode::NoLidar},
                      FaultCase{"imu_front:drop@5-8", Mode::Stopping},
                      FaultCase{"imu_rear:freeze@5-8", Mode::Stopping},
                      FaultCase{"imu_cab:nan@5-8", Mode::Stopping},
                      FaultCase{"imu_front:delay:100@5-8", Mode::Stopping},
                      FaultCase{"odom:drop@5-8", Mode::Stopping},
                      FaultCase{"odom:nan@5-8", Mode::Stopping},
                      FaultCase{"odom:freeze@5-8", Mode::Stopping},
                      FaultCase{"odom:delay:200@5-8", Mode::Stopping},
                      FaultCase{"joints:drop@5-8", Mode::Stopping},
                      FaultCase{"joints:nan@5-8", Mode::Stopping},
                      FaultCase{"joints:freeze@5-8", Mode::Stopping},
                      FaultCase{"joints:delay:250@5-8", Mode::Stopping}),
    [](const ::testing::TestParamInfo<FaultCase>& info) {
      std::string name = info.param.spec;  // "camera_front:drop@5-8" -> "camera_front_drop_5_8"
      for (char& ch : name) ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
      return name;
    });

Mode final_degraded(const Trace& trace) {
  for (size_t k = 30; k < trace.modes.size(); ++k) {
    if (trace.modes[k] != Mode::Nominal) return trace.modes[k];
  }
  return Mode::Nominal;
}

TEST(Watchdog, DelaysWithinTheLimitsAreTolerated) {
  for (const char* spec :
       {"camera_front:delay:100@5-8", "imu_cab:delay:30@5-8", "lidar_rear:delay:150@5-8", "odom:delay:40@5-8"}) {
    SCOPED_TRACE(spec);
    StreamRig rig(FaultPlan::parse(spec), WatchdogConfig{});
    EXPECT_EQ(final_degraded(rig.run(10'000)), Mode::Nominal);
  }
}

TEST(Watchdog, CamerasAndLidarsTogetherStop) {
  StreamRig rig(FaultPlan::parse("cameras:black@5-8,lidars:drop@5.5-7.5"), WatchdogConfig{});
  const Trace trace = rig.run(12'000);
  std::vector<Mode> sequence;
  for (size_t k = 30; k < trace.modes.size(); ++k) {
    if (sequence.empty() || sequence.back() != trace.modes[k]) sequence.push_back(trace.modes[k]);
  }
  // A camera first (no_camera), then both: stop; the lidars clear first, so
  // the machine leaves the stop without cameras, then returns to nominal.
  EXPECT_EQ(sequence, (std::vector<Mode>{Mode::Nominal, Mode::NoCamera, Mode::Stopping, Mode::Stopped, Mode::NoCamera,
                                         Mode::Nominal}));
}

TEST(Watchdog, AModelWithoutLidarStopsWithoutCamerasUnlessTheOperatorContinues) {
  WatchdogConfig baseline;
  baseline.model_uses_lidar = false;
  {
    StreamRig rig(FaultPlan::parse("camera_rear:black@5-8"), baseline);
    const Trace trace = rig.run(12'000);
    EXPECT_EQ(final_degraded(trace), Mode::Stopping);
    bool stopped = false;
    for (size_t k = 0; k < trace.modes.size(); ++k) {
      if (trace.modes[k] == Mode::Stopping) {
        EXPECT_NE(trace.reasons[k].find("camera_rear: black frame"), std::string::npos) << trace.reasons[k];
        EXPECT_NE(trace.reasons[k].find("the model has no lidar"), std::string::npos) << trace.reasons[k];
      }
      stopped = stopped || trace.modes[k] == Mode::Stopped;
    }
    EXPECT_TRUE(stopped);
  }
  baseline.continue_without_camera = true;
  {
    StreamRig rig(FaultPlan::parse("camera_rear:black@5-8"), baseline);
    EXPECT_EQ(final_degraded(rig.run(12'000)), Mode::NoCamera);
  }
  // A lidar fault changes nothing the baseline sees, but the mode says it.
  baseline.continue_without_camera = false;
  StreamRig rig(FaultPlan::parse("lidar_front:drop@5-8"), baseline);
  const Trace trace = rig.run(7'000);
  EXPECT_EQ(trace.modes.back(), Mode::NoLidar);
  EXPECT_FALSE(rig.watchdog().model_input().mask_bev);
  EXPECT_FALSE(rig.watchdog().model_input().mask_cameras);
}

TEST(Watchdog, ModeDecidesTheModelInput) {
  {
    StreamRig rig(FaultPlan::parse("camera_front:drop@5-8"), WatchdogConfig{});
    (void)rig.run(6'000);
    EXPECT_EQ(rig.watchdog().mode(), Mode::NoCamera);
    EXPECT_TRUE(rig.watchdog().model_input().mask_cameras);
    EXPECT_FALSE(rig.watchdog().model_input().mask_bev);
  }
  {
    StreamRig rig(FaultPlan::parse("lidar_rear:sparse@5-8"), WatchdogConfig{});
    (void)rig.run(6'000);
    EXPECT_EQ(rig.watchdog().mode(), Mode::NoLidar);
    EXPECT_FALSE(rig.watchdog().model_input().mask_cameras);
    EXPECT_TRUE(rig.watchdog().model_input().mask_bev);
  }
  StreamRig rig(FaultPlan{}, WatchdogConfig{});
  (void)rig.run(3'000);
  EXPECT_EQ(rig.watchdog().mode(), Mode::Nominal);
  EXPECT_STREQ(rig.watchdog().reason(), "");
  EXPECT_FALSE(rig.watchdog().model_input().mask_cameras || rig.watchdog().model_input().mask_bev);
}

TEST(Watchdog, StartsStoppedUntilEveryStreamHasSpokenFor25Ticks) {
  Watchdog wd;
  EXPECT_EQ(wd.mode(), Mode::Stopped);
  EXPECT_EQ(wd.update(0, -1, 0), Mode::Stopped);
  EXPECT_NE(std::string(wd.reason()).find("imu_front: no message yet"), std::string::npos) << wd.reason();
  EXPECT_EQ(wd.problem(StreamId::Odom), Problem::NoMessage);
  // Every stream but the rear camera: a camera alone is no_camera.
  int64_t t = 0;
  auto feed = [&](bool with_rear_camera) {
    for (StreamId s : kAllStreams) {
      if (s == StreamId::CameraRear && !with_rear_camera) continue;
      MessageSummary m;
      m.stream = s;
      m.stamp_ns = t;
      m.points = stream_kind(s) == StreamKind::Lidar ? 1000 : -1;
      m.content_hash = static_cast<uint64_t>(t / kMs) * 16 + static_cast<uint64_t>(stream_index(s)) + 1;
      wd.on_message(m);
    }
  };
  for (int k = 1; k <= 30; ++k) {
    t = k * kTickMs * kMs;
    feed(false);
    wd.update(t, -1, 0);
  }
  EXPECT_EQ(wd.mode(), Mode::NoCamera);
  EXPECT_NE(std::string(wd.reason()).find("camera_rear: no message yet"), std::string::npos) << wd.reason();
  int nominal_at = -1;
  for (int k = 31; k <= 80 && nominal_at < 0; ++k) {
    t = k * kTickMs * kMs;
    feed(true);
    if (wd.update(t, -1, 0) == Mode::Nominal) nominal_at = k;
  }
  EXPECT_EQ(nominal_at, 31 + 24);  // the 25th clear tick
}

TEST(Watchdog, FrozenCameraAfterThreeIdenticalFrames) {
  WatchdogConfig config;
  Watchdog wd(config);
  auto frame = [&](int64_t ms, uint64_t hash) {
    MessageSummary m;
    m.stream = StreamId::CameraFront;
    m.stamp_ns = ms * kMs;
    m.content_hash = hash;
    wd.on_message(m);
    wd.update(ms * kMs, -1, 0);
    return wd.problem(StreamId::CameraFront);
  };
  EXPECT_EQ(frame(0, 7), Problem::None);
  EXPECT_EQ(frame(66, 7), Problem::None);    // twice
  EXPECT_EQ(frame(133, 8), Problem::None);   // a new image resets the run
  EXPECT_EQ(frame(200, 8), Problem::None);
  EXPECT_EQ(frame(266, 8), Problem::Frozen); // the third identical frame
  EXPECT_NE(std::string(wd.reason()).find("camera_front: frozen, the same image 3 times in a row"), std::string::npos)
      << wd.reason();
  EXPECT_EQ(frame(333, 8), Problem::Frozen);
  EXPECT_EQ(frame(400, 9), Problem::None);
  EXPECT_EQ(frame(466, 0), Problem::None);   // no hash: no freeze check
  EXPECT_EQ(frame(533, 0), Problem::None);
  EXPECT_EQ(frame(600, 0), Problem::None);
}

TEST(Watchdog, OdometryRepeatingAtRestIsHealthy) {
  // At rest odometry and joints repeat; their summaries carry no hash then
  // (numeric_summary's repeats_expected), so a standing machine is nominal.
  // The price: a frozen odometry while at rest is not detectable by content.
  StreamRig rig(FaultPlan::parse("odom:freeze@5-8"), WatchdogConfig{}, /*cruise_vx=*/0.0);
  EXPECT_EQ(final_degraded(rig.run(10'000)), Mode::Nominal);
}

TEST(Watchdog, UsualLidarPointsTrackSlowChangesAndIgnoreSparseSweeps) {
  Watchdog wd;
  int64_t t = 0;
  auto sweep = [&](int64_t points) {
    t += 100 * kMs;
    MessageSummary m;
    m.stream = StreamId::LidarRear;
    m.stamp_ns = t;
    m.points = points;
    m.content_hash = static_cast<uint64_t>(t);
    wd.on_message(m);
    wd.update(t, -1, 0);
    return wd.problem(StreamId::LidarRear);
  };
  EXPECT_EQ(sweep(30000), Problem::None);
  EXPECT_DOUBLE_EQ(wd.usual_points(StreamId::LidarRear), 30000);
  // A 50 % decline over 20 s (an open area) stays healthy and is followed.
  for (int i = 1; i <= 200; ++i) EXPECT_EQ(sweep(30000 - 75 * i), Problem::None) << i;
  EXPECT_NEAR(wd.usual_points(StreamId::LidarRear), 15000, 2000);  // the EMA lags ~1400 behind
  const double before = wd.usual_points(StreamId::LidarRear);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(sweep(700), Problem::Sparse);  // 95 % removed
  EXPECT_DOUBLE_EQ(wd.usual_points(StreamId::LidarRear), before);
  EXPECT_NE(std::string(wd.reason()).find("lidar_rear: sparse, 700 points < 10 % of the usual"), std::string::npos)
      << wd.reason();
  EXPECT_EQ(sweep(15000), Problem::None);
  EXPECT_EQ(sweep(0), Problem::Sparse);  // an empty sweep is never usual
  // A configured nominal count catches a lidar that is sparse from its first sweep.
  WatchdogConfig config;
  config.nominal_points = {20000, 20000};
  Watchdog configured(config);
  MessageSummary m;
  m.stream = StreamId::LidarFront;
  m.points = 1000;
  configured.on_message(m);
  configured.update(0, -1, 0);
  EXPECT_EQ(configured.problem(StreamId::LidarFront), Problem::Sparse);
}

TEST(Watchdog, InferenceOverrunStopsAfter600ms) {
  WatchdogConfig config;
  Watchdog wd(config);
  auto healthy = [&](int64_t now) {
    for (StreamId s : kAllStreams) {
      MessageSummary m;
      m.stream = s;
      m.stamp_ns = now;
      m.points = stream_kind(s) == StreamKind::Lidar ? 1000 : -1;
      m.content_hash = static_cast<uint64_t>(now) + static_cast<uint64_t>(stream_index(s)) + 1;
      wd.on_message(m);
    }
  };
  // No chunk yet: not an overrun.
  for (int k = 0; k < 40; ++k) {
    healthy(k * kTickMs * kMs);
    wd.update(k * kTickMs * kMs, -1, 0);
  }
  ASSERT_EQ(wd.mode(), Mode::Nominal);
  const int64_t arrival = 40 * kTickMs * kMs;  // the last chunk
  int stopping_at = -1;
  for (int k = 40; k < 80 && stopping_at < 0; ++k) {
    healthy(k * kTickMs * kMs);
    if (wd.update(k * kTickMs * kMs, arrival, 1.0) == Mode::Stopping) stopping_at = k;
  }
  // 600 ms = 15 ticks; the limit is crossed just after tick 55.
  EXPECT_GE(stopping_at * kTickMs * kMs - arrival, config.overrun_ns);
  EXPECT_LE(stopping_at * kTickMs * kMs - arrival, config.overrun_ns + 2 * kTickMs * kMs);
  EXPECT_NE(std::string(wd.reason()).find("inference: no new chunk for 640 ms (limit 600 ms)"), std::string::npos)
      << wd.reason();
}

TEST(Watchdog, NamesAndLevels) {
  EXPECT_STREQ(mode_name(Mode::Nominal), "nominal");
  EXPECT_STREQ(mode_name(Mode::NoCamera), "no_camera");
  EXPECT_STREQ(mode_name(Mode::NoLidar), "no_lidar");
  EXPECT_STREQ(mode_name(Mode::Stopping), "stopping");
  EXPECT_STREQ(mode_name(Mode::Stopped), "stopped");
  EXPECT_EQ(mode_level(Mode::Nominal), 0);
  EXPECT_EQ(mode_level(Mode::NoCamera), 1);
  EXPECT_EQ(mode_level(Mode::NoLidar), 1);
  EXPECT_EQ(mode_level(Mode::Stopping), 2);
  EXPECT_EQ(mode_level(Mode::Stopped), 2);
}

// The summary helpers.

TEST(Summaries, BlackIsAtLeast999PermilleDarkPixels) {
  const int64_t h = 40, w = 50, pixels = h * w;  // 2000 pixels: 2 may be bright
  std::vector<uint8_t> rgb(static_cast<size_t>(pixels * 3), 4);  // 4 is still dark
  EXPECT_TRUE(camera_summary(StreamId::CameraFront, 0, rgb.data(), h, w, w * 3).black);
  rgb[3 * 10 + 2] = 5;  // one channel of one pixel
  rgb[3 * 900 + 0] = 255;
  EXPECT_TRUE(camera_summary(StreamId::CameraFront, 0, rgb.data(), h, w, w * 3).black);
  rgb[3 * 1999 + 1] = 5;  // the third bright pixel: 0.15 %
  EXPECT_FALSE(camera_summary(StreamId::CameraFront, 0, rgb.data(), h, w, w * 3).black);
  // Padded rows: the padding is not looked at.
  std::vector<uint8_t> padded(static_cast<size_t>(h * (w * 3 + 6)), 255);
  for (int64_t y = 0; y < h; ++y) std::fill_n(padded.begin() + y * (w * 3 + 6), w * 3, 0);
  EXPECT_TRUE(camera_summary(StreamId::CameraRear, 0, padded.data(), h, w, w * 3 + 6).black);
}

TEST(Summaries, ContentHashSeesAnyChangeInSmallBuffersAndNoiseInLargeOnes) {
  std::vector<uint8_t> small(1000, 3);
  const uint64_t a = content_hash(small.data(), small.size());
  small[999] = 4;
  EXPECT_NE(content_hash(small.data(), small.size()), a);
  EXPECT_NE(content_hash(small.data(), 999), content_hash(small.data(), 1000));
  EXPECT_NE(content_hash(nullptr, 0), 0u);
  // A 640x480 frame: the same pixels hash the same, sensor-like noise differs.
  std::vector<uint8_t> frame(640 * 480 * 3);
  uint64_t s = 1;
  for (auto& v : frame) v = static_cast<uint8_t>((s = splitmix64(s)) & 7);
  const std::vector<uint8_t> copy = frame;
  EXPECT_EQ(content_hash(frame.data(), frame.size()), content_hash(copy.data(), copy.size()));
  std::vector<uint8_t> next = frame;
  for (auto& v : next) v = static_cast<uint8_t>(v ^ ((s = splitmix64(s)) & 1));
  EXPECT_NE(content_hash(next.data(), next.size()), content_hash(frame.data(), frame.size()));
}

TEST(Summaries, LidarCountsFinitePointsAndNumericFieldsAreChecked) {
  // Points of 16 bytes: x, y, z float32 at offset 4.
  std::vector<uint8_t> cloud(10 * 16, 0);
  const float nan = std::nanf("");
  std::memcpy(cloud.data() + 3 * 16 + 4 + 4, &nan, 4);  // y of point 3
  const MessageSummary m = lidar_summary(StreamId::LidarFront, 5, cloud.data(), 10, 16, 4);
  EXPECT_EQ(m.points, 9);
  EXPECT_TRUE(m.finite);
  EXPECT_NE(m.content_hash, 0u);
  EXPECT_EQ(m.stamp_ns, 5);

  double values[4] = {1, 2, 3, 4};
  EXPECT_TRUE(numeric_summary(StreamId::ImuCab, 0, values, 4, false).finite);
  EXPECT_NE(numeric_summary(StreamId::ImuCab, 0, values, 4, false).content_hash, 0u);
  EXPECT_EQ(numeric_summary(StreamId::Odom, 0, values, 4, true).content_hash, 0u);
  values[2] = std::nan("");
  EXPECT_FALSE(numeric_summary(StreamId::ImuCab, 0, values, 4, false).finite);
  values[2] = INFINITY;
  EXPECT_FALSE(numeric_summary(StreamId::Joints, 0, values, 4, true).finite);
}

}  // namespace
}  // namespace sensvla::runtime
