// One training/evaluation sample of SPEC §3 and how it is assembled from a
// Recording at a kept tick t0. Torch-free: the loader collates samples into
// tensors (loader.h).
//
// Legend: V = 2 camera views (0 front, 1 rear), H x W pixels, N points,
// L = history length (10), A = chunk length (10).
//
// Units and frames (physical units unless `normalized` is set, then the
// state, history and action values are z-scores of NormStats):
//   cameras   (V) RGB images (H, W, 3) uint8, the latest frame at or before t0
//   points    (N, 5) float: x, y, z (m, lidar_front frame at t0, ego-motion
//             compensated), intensity (as recorded), time lag t0 - point time (s, >= 0)
//   state     (20) SPEC §1 order: vx (odom twist.linear.x, m/s), yaw_rate
//             (odom twist.angular.z, rad/s), then per IMU front/rear/cab
//             linear_acceleration (m/s^2) and angular_velocity (rad/s) in the IMU frame
//   history   (L, 20) the same at t0 - k*history_stride ticks, k = L..1 (oldest first)
//   history_keep (L) 1 = step present; 0 = dropped by a transform (values zeroed)
//   actions   (A, 6) step k at t0 + k*chunk_stride ticks: [vx, steer, dx, dy,
//             arm_rate, bucket_rate] — vx/steer/arm/bucket from /vehicle/command,
//             (dx, dy) = displacement of base_link from step k to k+1 in the
//             base_link frame at step 0 (m)
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/norm_stats.h"
#include "data/recording.h"
#include "io/image_codec.h"

namespace sensvla::data {

constexpr int kPointFeatures = 5;

struct Sample {
  std::string sequence;    // recording name
  std::string task_group;  // "loading" | "driving" | ""
  int64_t t0_ns = 0;
  std::string prompt;      // /task/prompt active at t0 ("" before the first)

  std::array<io::RgbImage, Topics::kCameras> cameras;  // (H, W, 3) each
  bool cameras_present = true;  // false after the no-cam transform (images empty)

  std::vector<float> points;  // (N, 5)
  int64_t point_count() const { return static_cast<int64_t>(points.size()) / kPointFeatures; }

  std::array<float, kStateDim> state{};  // (20)
  std::vector<float> history;            // (L, 20), oldest first
  std::vector<uint8_t> history_keep;     // (L)
  bool history_present = true;           // false: the whole history is masked
  std::vector<float> actions;            // (A, 6)
  bool normalized = false;               // state/history/actions in z-space
};

// The cheap part: state, history and action chunk (no file access). The tick
// must be one the index kept (the needed samples are then within tolerance).
// `with_actions` false leaves `actions` empty and reads nothing after t0
// but the odometry sample that brackets t0 (live: no future yet).
void assemble_lowdim(const Recording& r, int64_t t0, const DataConfig& config, Sample* out, bool with_actions = true);
// The action chunk at t0 alone (assemble_lowdim's last step).
void assemble_actions(const Recording& r, int64_t t0, const DataConfig& config, Sample* out);

// State vector at a tick: odometry twist interpolated, IMUs nearest sample.
std::array<float, kStateDim> state_at(const Recording& r, int64_t t);
// base_link in odom at t: decoupled SE(3) interpolation between the two
// bracketing odometry samples (clamped to the first/last sample outside).
Pose odom_pose_at(const Recording& r, int64_t t);

// The prompt active at t0.
std::string prompt_at(const Recording& r, int64_t t0);

}  // namespace sensvla::data
