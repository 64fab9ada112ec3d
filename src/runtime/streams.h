// The sensor streams the runtime watches (SPEC §2, §10), by one small id,
// with the names the fault spec uses for them and the kind that decides
// which health rules and which mode apply to each.
//
//   id            name           kind    staleness limit (SPEC §10)
//   CameraFront   camera_front   camera  200 ms
//   CameraRear    camera_rear    camera  200 ms
//   LidarFront    lidar_front    lidar   300 ms
//   LidarRear     lidar_rear     lidar   300 ms
//   ImuFront      imu_front      imu      50 ms
//   ImuRear       imu_rear       imu      50 ms
//   ImuCab        imu_cab        imu      50 ms
//   Odom          odom           odom    100 ms
//   Joints        joints         joints  100 ms
//
// Mapping a ROS topic to its stream is the message layer's job (it owns the
// topic names, data/recording.h `Topics`). Torch-free, header only.
#pragma once

#include <array>
#include <cstdint>

namespace sensvla::runtime {

enum class StreamId : uint8_t {
  CameraFront, CameraRear, LidarFront, LidarRear, ImuFront, ImuRear, ImuCab, Odom, Joints
};
inline constexpr int kStreamCount = 9;

enum class StreamKind : uint8_t { Camera, Lidar, Imu, Odom, Joints };

inline constexpr std::array<StreamId, kStreamCount> kAllStreams = {
    StreamId::CameraFront, StreamId::CameraRear, StreamId::LidarFront, StreamId::LidarRear, StreamId::ImuFront,
    StreamId::ImuRear,     StreamId::ImuCab,     StreamId::Odom,       StreamId::Joints};

constexpr int stream_index(StreamId s) { return static_cast<int>(s); }

constexpr StreamKind stream_kind(StreamId s) {
  switch (s) {
    case StreamId::CameraFront:
    case StreamId::CameraRear: return StreamKind::Camera;
    case StreamId::LidarFront:
    case StreamId::LidarRear: return StreamKind::Lidar;
    case StreamId::ImuFront:
    case StreamId::ImuRear:
    case StreamId::ImuCab: return StreamKind::Imu;
    case StreamId::Odom: return StreamKind::Odom;
    case StreamId::Joints: return StreamKind::Joints;
  }
  return StreamKind::Joints;
}

// "camera_front", ... (the fault spec's target names, SPEC §10).
constexpr const char* stream_name(StreamId s) {
  constexpr const char* kNames[kStreamCount] = {"camera_front", "camera_rear", "lidar_front", "lidar_rear", "imu_front",
                                                "imu_rear",     "imu_cab",     "odom",        "joints"};
  return kNames[stream_index(s)];
}

}  // namespace sensvla::runtime
