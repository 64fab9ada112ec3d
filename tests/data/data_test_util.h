// Hand-built MCAP recordings for the dataset tests: every topic of SPEC §2
// at its rate, with known stamps, a machine driving a known circle, and
// hooks to inject exactly one fault (drop or re-stamp messages of a topic,
// leave out calibration). Stamps of a topic are base + offset + i * period.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "io/image_codec.h"
#include "io/mcap_writer.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"

namespace sensvla::testing {

constexpr int64_t kBaseNs = 1'000'000'000'000;  // 1000 s: away from zero so "before the start" is representable
constexpr int64_t kMs = 1'000'000;

struct Fixture {
  double duration_s = 6.0;
  double speed = 2.0;       // m/s along the circle
  double yaw_rate = 0.3;    // rad/s (radius speed / yaw_rate)
  std::string scenario = "loading";
  bool tf_lidar_rear = true;
  bool camera_info_front = true;
  bool raw_front_camera = false;  // sensor_msgs/Image instead of JPEG
  // Return false to drop message i of `topic` with nominal stamp `stamp`.
  std::function<bool(const std::string& topic, int i, int64_t stamp)> keep;
  // May change the header stamp of message i of `topic` (its log time and
  // place in the file stay the nominal ones).
  std::function<int64_t(const std::string& topic, int i, int64_t stamp)> restamp;
  // When >= 0, the imu_front message with this index carries NaN acceleration.
  int imu_front_nan_index = -1;
  // When set, the front camera publishes exactly at these stamps (ns).
  std::vector<int64_t> camera_front_stamps;
  io::WriterOptions writer;
  // Lidar extrinsics (base_link <- sensor); lidar_front is ~2 m ahead, rear ~2 m behind and yawed.
  double front_x = 2.0, rear_x = -2.0, rear_yaw = 3.14159265358979 / 2;
  // Points per sweep, on a static wall x = 25 m (odom) seen from both lidars.
  int points_per_sweep = 32;
};

// Pose of base_link in odom at time t (ns): a circle through the origin.
struct CirclePose {
  double x, y, yaw;
};
inline CirclePose circle_pose(const Fixture& f, int64_t t) {
  const double s = static_cast<double>(t - kBaseNs) * 1e-9;
  const double yaw = f.yaw_rate * s, r = f.speed / f.yaw_rate;
  return {r * std::sin(yaw), r * (1 - std::cos(yaw)), yaw};
}

// World (odom) position of wall point j.
inline void wall_point(int j, int n, double* x, double* y, double* z) {
  *x = 25.0;
  *y = -8.0 + 16.0 * j / std::max(1, n - 1);
  *z = 0.5 + 0.1 * (j % 5);
}

// Sensor pose in base_link (planar: x offset and yaw).
inline void lidar_extrinsics(const Fixture& f, int lidar, double* x, double* yaw) {
  *x = lidar == 0 ? f.front_x : f.rear_x;
  *yaw = lidar == 0 ? 0.0 : f.rear_yaw;
}

// Each wall point j is hit at offset t_j = j * 0.09 / n after the sweep
// start, from the machine's pose at that instant (a rolling shutter).
io::msg::PointCloud2 wall_sweep(const Fixture& f, int lidar, int64_t stamp, const std::string& frame);

// Writes the recording; returns the path.
std::string write_fixture(const std::string& path, const Fixture& f);

}  // namespace sensvla::testing
