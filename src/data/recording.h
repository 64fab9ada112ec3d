// One recording (SPEC §2) loaded for time sync: the low-rate streams decoded
// into time series, the heavy streams (camera frames, lidar sweeps) as
// stamped references to re-read at sample assembly, the static calibration,
// the task group and the damage found on the way.
//
// Loading reads the file once in on-disk order through a RecordingBuilder
// (recording_builder.h, which also grows live recordings), so a stamp lower
// than its predecessor on the same topic is seen as the recorder wrote it:
// such steps are kept as `backwards` events (the index discards the ticks
// whose window they touch) and each stream is kept sorted by stamp. A
// message that does not decode, or a cloud/image whose layout is unusable,
// is a Problem line and is left out of its stream; the reader's own damage
// reports (truncated tail, corrupt chunk) are kept the same way. Torch-free.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "data/geometry.h"

namespace sensvla::data {

// Topics of SPEC §2. Cameras: index 0 front, 1 rear. Lidars: 0 front, 1 rear.
// IMUs: 0 front, 1 rear, 2 cab (the state vector's order).
struct Topics {
  static constexpr int kCameras = 2, kLidars = 2, kImus = 3;
  static const std::array<const char*, kCameras> camera_compressed;
  static const std::array<const char*, kCameras> camera_raw;  // sensor_msgs/Image alternative
  static const std::array<const char*, kCameras> camera_info;
  static const std::array<const char*, kLidars> lidar;
  static const std::array<const char*, kImus> imu;
  static const char* const odom;
  static const char* const joints;
  static const char* const command;
  static const char* const tf_static;
  static const char* const prompt;
};

struct ImuValue {
  Vec3 accel, gyro;  // linear_acceleration m/s^2, angular_velocity rad/s, in the IMU's own frame
};
struct OdomValue {
  Pose pose;           // base_link in odom
  double vx = 0;       // twist.linear.x, m/s (base_link)
  double yaw_rate = 0; // twist.angular.z, rad/s
};
struct JointValue {
  double articulation = 0, boom = 0, bucket = 0;  // rad
};
struct CommandValue {
  double vx = 0, articulation = 0, boom_rate = 0, bucket_rate = 0;
};
// Where a heavy message lies in the file (or a live recording's store), to
// fetch it again.
struct MessageRef {
  uint64_t log_time = 0;
  uint32_t sequence = 0;  // the channel's MCAP sequence; live: the arrival number
  bool raw_image = false;  // camera: sensor_msgs/Image instead of CompressedImage
};

// A stamp that is lower than the one before it on the same topic.
struct BackwardsStep {
  std::string topic;
  int64_t previous_ns = 0, stamp_ns = 0;
};

template <class T>
struct Series {
  std::vector<int64_t> stamps;  // ns, ascending (ties in arrival order)
  std::vector<T> values;
  size_t size() const { return stamps.size(); }
};

struct Recording {
  std::string path;
  std::string name;        // file name without .mcap: the sequence id
  std::string task_group;  // "loading", "driving", or "" when unknown
  std::map<std::string, std::string> metadata;  // the "sensvla" record

  Series<CommandValue> command;
  Series<OdomValue> odom;
  Series<JointValue> joints;
  std::array<Series<ImuValue>, Topics::kImus> imu;
  std::array<Series<MessageRef>, Topics::kCameras> camera;
  std::array<Series<MessageRef>, Topics::kLidars> lidar;
  Series<std::string> prompt;  // stamped by log time (std_msgs/String has no header)

  // Extrinsics resolved to base_link, by frame id (base_link itself included).
  std::map<std::string, Pose> frames;
  std::array<std::string, Topics::kCameras> camera_frame;
  std::array<std::string, Topics::kLidars> lidar_frame;
  std::array<bool, Topics::kCameras> camera_info{};
  // Empty when calibration is complete, else what is missing (first item).
  std::string calibration_problem;

  std::vector<BackwardsStep> backwards;
  std::vector<std::string> problems;  // one line each, with file and offset
};

// Reads `path`; throws BadInput only when the file is not readable MCAP at all.
Recording load_recording(const std::string& path);

// Pose of `frame` w.r.t. base_link; throws BadInput naming the recording
// when the frame has no extrinsics (callers check calibration first).
const Pose& frame_pose(const Recording& r, const std::string& frame);

}  // namespace sensvla::data
