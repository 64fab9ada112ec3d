// Time sync of SPEC §3: for every control tick t0 (a /vehicle/command
// stamp) the decision whether a sample can be built, and if not the one
// reason why. The rules are tried in a fixed order and the first that fails
// names the discard, so kept + sum(discarded) = ticks:
//
//   1 calibration      /tf_static lacks a sensor frame or a camera lacks CameraInfo
//   2 sequence_edge    the history (t0 - L*hs ticks) or the chunk's end pose
//                      (t0 + A*cs ticks) lies outside the recorded command range
//   3 time_backwards   a stamp lower than its predecessor on some topic, with
//                      either stamp inside the tick's window [t0 - history - lidar
//                      window - tolerance, t0 + chunk + tolerance]
//   4 command_missing  no command within half a tick of a history or chunk step
//   5 camera           a view has no frame at or before t0 at most camera_max_age old
//   6 lidar            a lidar has fewer than min_lidar_sweeps stamps in (t0 - window, t0]
//   7 sensor_gap       the nearest IMU/odometry/joint sample is more than
//                      sensor_tolerance from a needed tick (state ticks need
//                      odom + 3 IMUs, chunk steps 0..A need odom, t0 needs joints)
//
// Torch-free.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/config.h"
#include "data/recording.h"

namespace sensvla::data {

enum class Discard : int8_t {
  Kept = -1,
  Calibration = 0,
  SequenceEdge,
  TimeBackwards,
  CommandMissing,
  Camera,
  Lidar,
  SensorGap,
};
constexpr int kDiscardReasons = 7;
// "calibration", "sequence_edge", ... (the JSON keys of the report).
const char* discard_name(Discard reason);
const std::array<Discard, kDiscardReasons>& discard_order();

struct TickDecision {
  int64_t t0_ns = 0;
  Discard reason = Discard::Kept;
};

// The decisions for every command tick of `r`, in stamp order.
std::vector<TickDecision> sync_ticks(const Recording& r, const DataConfig& config);

// Live, where t0 is now and nothing after it has arrived: the rules that
// the past decides, in the same order, with `detail` (optional) set to a
// one-line reason naming the stream and the tick:
//   1 calibration     as above
//   3 time_backwards  over [t0 - history - lidar window - tolerance, t0 + tolerance]
//   5 camera          a frame at or before t0 in each view; its age is stream
//                     health (SPEC §10 masks a stale view instead)
//   7 sensor_gap      history ticks as above (odom + 3 IMUs); at t0 itself the
//                     sample there is usually still in flight, so the newest
//                     odom, IMU and joint samples at or before t0 may be one
//                     control tick + sensor_tolerance old
// Not 2 and 4 (the command stream is the runtime's own output), not 6 (lidar
// health: SPEC §10 masks the BEV), nor the chunk's needs (the future).
Discard decide_live(const Recording& r, const DataConfig& config, int64_t t0, std::string* detail = nullptr);

// Index of the sample of `stamps` nearest to t (stamps ascending, non-empty), or -1 if empty.
int64_t nearest(const std::vector<int64_t>& stamps, int64_t t);
// Index of the last stamp <= t, or -1.
int64_t last_at_or_before(const std::vector<int64_t>& stamps, int64_t t);

// Tick arithmetic in nanoseconds.
inline int64_t tick_ns(const DataConfig& c) { return static_cast<int64_t>(1e9 / c.control_hz + 0.5); }
inline int64_t seconds_ns(double s) { return static_cast<int64_t>(s * 1e9 + (s >= 0 ? 0.5 : -0.5)); }

}  // namespace sensvla::data
