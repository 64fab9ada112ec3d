// Sensor models: spinning lidar and IMU, and the mount poses of every
// sensor; the ray-cast RGB camera is in camera.h.
//
// Lidar points are reported the way a real spinning unit reports them: in
// the sensor frame *at each firing's own time* (no motion compensation),
// with t = seconds since the sweep start (the header stamp), so the machine
// moving during the 100 ms sweep shows in the data and t lets a consumer
// undo it. Columns fire counter-clockwise from the sensor's +x axis.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "sim/presets.h"
#include "sim/rng.h"
#include "sim/world.h"

namespace sensvla::sim {

// base_link <- sensor for a lidar/IMU mount (x forward, z up).
Pose mount_pose(const Mount& m);
// base_link <- optical frame for a camera mount.
Pose camera_mount_pose(const Mount& m);

struct LidarPoint {
  float x, y, z;      // sensor frame at firing time, m
  float intensity;    // 0..255
  float t;            // s since the sweep start
  uint16_t ring;      // 0 = lowest beam
};

// One sweep starting at the pose pose_at(0); pose_at(dt) is world <- sensor
// dt seconds into the sweep. fans: each beam's static cast starts where the
// beam below it in the column bounds its first hit (exact over terrain and
// pile, World::fan_bounded()); false casts every beam from the sensor, the
// reference the tests hold the bounded sweep to.
void lidar_sweep(const LidarSpec& spec, const World& world, const std::function<Pose(double)>& pose_at,
                 int segment_hint, Rng& rng, std::vector<LidarPoint>* out, bool fans = true);
// Beam elevation of channel `ring` (rad) and azimuth of `column` (rad).
double lidar_elevation(const LidarSpec& spec, int ring);
double lidar_azimuth(const LidarSpec& spec, int column);

struct ImuBias {
  Vec3 accel, gyro;
  static ImuBias draw(const ImuSpec& spec, Rng& rng);
};
struct ImuReading {
  Vec3 accel;  // specific force in the IMU frame (reads +9.81 z at rest), m/s^2
  Vec3 gyro;   // angular rate in the IMU frame, rad/s
};
// From three world poses of the IMU h seconds apart (ending at time t).
ImuReading imu_read(const ImuSpec& spec, const Pose& p0, const Pose& p1, const Pose& p2, double h, double speed,
                    double t, const ImuBias& bias, Rng& rng);

}  // namespace sensvla::sim
