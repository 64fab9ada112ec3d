// Simulator presets: every sensor's rate, resolution, noise and mount, the
// per-stream timing faults and the dataset fault shares. `demo` is the
// cheap set (a 16-channel lidar, small cameras) meant for >= 20x real time
// on one core (~20x loading, ~20.7x driving on 2026-12-18, a few % more
// since: docs/benchmarks.md); `paper` models the paper's sensor set (a
// 64-channel lidar, VGA cameras) and runs slower. Mounts are in base_link (SPEC §1: the rear
// body, origin at the articulation joint on the ground).
#pragma once

#include <string>

#include "sim/geometry.h"

namespace sensvla::sim {

struct Mount {
  Vec3 xyz;
  double yaw = 0, pitch = 0;  // rad; pitch positive = tilted down
};

struct LidarSpec {
  int channels = 16;
  double vfov_min_deg = -15, vfov_max_deg = 15;  // beams evenly spaced, ring 0 lowest
  int columns = 512;           // firings per revolution
  double rate_hz = 10;
  double min_range = 0.8, max_range = 80;  // m
  double range_noise = 0.02;   // m, sigma (Rng::bounded_normal: near-Gaussian, ends at 4.88 sigma)
  double dropout = 0.02;       // base probability that a return is lost
  Mount mount;
};

struct CameraSpec {
  int width = 128, height = 96;
  double hfov_deg = 90;
  double rate_hz = 15;
  int jpeg_quality = 85;
  double noise = 2.0;          // pixel noise sigma at unit gain, 8-bit levels
  double gain = 1.0;           // underground cameras raise the gain (and the noise)
  Mount mount;
};

struct ImuSpec {
  double rate_hz = 100;
  double accel_noise = 0.05;   // m/s^2 per sample
  double gyro_noise = 0.003;   // rad/s per sample
  double accel_bias = 0.05;    // m/s^2, sigma of the per-sequence bias
  double gyro_bias = 0.002;    // rad/s
  double vibration = 0.25;     // m/s^2 amplitude of engine vibration at idle
  double engine_hz = 28;       // vibration frequency at idle (rises with speed)
};

// Timing imperfections of one stream.
struct StreamTiming {
  double jitter_ms = 1.0;      // sigma of the acquisition time around the nominal tick
  double latency_ms = 2.0;     // mean delay from acquisition (header stamp) to log time
  double drop = 0.002;         // probability that a message is lost
};

struct FaultSpec {
  double outage_share = 0.10;             // sequences with one sensor silent for a while
  double outage_min_s = 1.0, outage_max_s = 4.0;
  double missing_calibration_share = 0.05;  // sequences missing a tf frame or a CameraInfo
  bool timing = true;                     // jitter, latency and drops on every stream
};

// BEV ground-truth grid in the lidar_front frame (defaults: the
// LidarConfig range of src/core/config.h at twice its pillar size).
struct BevSpec {
  double x_min = -30.4, x_max = 40.0, y_min = -25.6, y_max = 25.6;
  double resolution = 0.4;
};

struct Preset {
  std::string name;
  LidarSpec lidar_front, lidar_rear;
  CameraSpec camera_front, camera_rear;
  ImuSpec imu;
  Mount imu_front, imu_rear, imu_cab;  // imu_front rides on the front body (see docs/sim.md)
  double control_hz = 25, odom_hz = 25, joints_hz = 25, camera_info_hz = 1;
  StreamTiming lidar_timing{0.5, 8.0, 0.003}, camera_timing{2.0, 25.0, 0.005}, imu_timing{0.3, 1.0, 0.001},
      state_timing{0.5, 2.0, 0.001};
  BevSpec bev;
  FaultSpec faults;
};

Preset demo_preset();
Preset paper_preset();
// "demo" or "paper"; BadInput otherwise.
Preset preset_by_name(const std::string& name);

}  // namespace sensvla::sim
