// The ROS 2 message types of SPEC §2 as plain structs, with CDR encode and
// decode (cdr.h) and a JSON view whose field names and nesting match what
// @foxglove/rosmsg2-serialization produces (used by tests and `inspect`).
//
// Field names and order are those of the .msg definitions in
// msg_definitions.cpp; arrays are std::array, sequences std::vector.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace sensvla::io {

class McapWriter;

namespace msg {

struct Time {
  int32_t sec = 0;
  uint32_t nanosec = 0;
};
struct Header {
  Time stamp;
  std::string frame_id;
};
struct String {
  std::string data;
};
struct Vector3 {
  double x = 0, y = 0, z = 0;
};
struct Point {
  double x = 0, y = 0, z = 0;
};
struct Quaternion {
  double x = 0, y = 0, z = 0, w = 1;
};
struct Pose {
  Point position;
  Quaternion orientation;
};
struct PoseWithCovariance {
  Pose pose;
  std::array<double, 36> covariance{};  // row-major 6x6 over (x, y, z, roll, pitch, yaw)
};
struct Twist {
  Vector3 linear, angular;
};
struct TwistWithCovariance {
  Twist twist;
  std::array<double, 36> covariance{};
};
struct Transform {
  Vector3 translation;
  Quaternion rotation;
};
struct TransformStamped {
  Header header;
  std::string child_frame_id;
  Transform transform;
};
struct TFMessage {
  std::vector<TransformStamped> transforms;
};
struct PointField {
  enum : uint8_t { INT8 = 1, UINT8 = 2, INT16 = 3, UINT16 = 4, INT32 = 5, UINT32 = 6, FLOAT32 = 7, FLOAT64 = 8 };
  std::string name;
  uint32_t offset = 0;
  uint8_t datatype = 0;
  uint32_t count = 1;
};
struct PointCloud2 {
  Header header;
  uint32_t height = 1, width = 0;
  std::vector<PointField> fields;
  bool is_bigendian = false;
  uint32_t point_step = 0, row_step = 0;
  std::vector<uint8_t> data;  // height rows of row_step bytes; point i of a row at i * point_step
  bool is_dense = true;
};
struct CompressedImage {
  Header header;
  std::string format;  // "jpeg", "png"
  std::vector<uint8_t> data;
};
struct Image {
  Header header;
  uint32_t height = 0, width = 0;
  std::string encoding;  // "rgb8", "mono8", "32FC1", ...
  uint8_t is_bigendian = 0;
  uint32_t step = 0;  // bytes per row
  std::vector<uint8_t> data;
};
struct RegionOfInterest {
  uint32_t x_offset = 0, y_offset = 0, height = 0, width = 0;
  bool do_rectify = false;
};
struct CameraInfo {
  Header header;
  uint32_t height = 0, width = 0;
  std::string distortion_model;  // "plumb_bob", "rational_polynomial", "equidistant"
  std::vector<double> d;
  std::array<double, 9> k{};   // 3x3 intrinsics, row-major
  std::array<double, 9> r{};   // 3x3 rectification
  std::array<double, 12> p{};  // 3x4 projection
  uint32_t binning_x = 0, binning_y = 0;
  RegionOfInterest roi;
};
struct Imu {
  Header header;
  Quaternion orientation;
  std::array<double, 9> orientation_covariance{};  // [0] = -1: orientation unknown
  Vector3 angular_velocity;                        // rad/s
  std::array<double, 9> angular_velocity_covariance{};
  Vector3 linear_acceleration;                     // m/s^2
  std::array<double, 9> linear_acceleration_covariance{};
};
struct JointState {
  Header header;
  std::vector<std::string> name;
  std::vector<double> position, velocity, effort;
};
struct Odometry {
  Header header;  // frame of the pose (odom)
  std::string child_frame_id;  // frame of the twist (base_link)
  PoseWithCovariance pose;
  TwistWithCovariance twist;
};
struct LoaderCommand {
  Header header;
  double vx = 0;            // m/s, negative = reverse
  double articulation = 0;  // rad, positive = front body turned left
  double boom_rate = 0;     // rad/s
  double bucket_rate = 0;   // rad/s
};

}  // namespace msg

// The ROS type name of each message struct ("sensor_msgs/msg/Imu").
template <class T>
const char* ros_type_name();

// CDR encoding with the encapsulation header (little endian unless asked).
template <class T>
std::vector<uint8_t> encode(const T& message, bool big_endian = false);
// Throws BadInput naming the type, field and offset on malformed data.
template <class T>
T decode(const uint8_t* data, size_t size);
// Decodes into an existing message, reusing the storage of its sequences:
// a decode loop then allocates (and faults in) a 1 MB cloud buffer once,
// not once per message. On error *message is left partly overwritten.
template <class T>
void decode_into(const uint8_t* data, size_t size, T* message);

template <class T>
nlohmann::json to_json(const T& message);
// Decodes a message of a known type (full or short name) straight to JSON.
nlohmann::json decode_to_json(const std::string& type, const uint8_t* data, size_t size);
// Known type names whose messages decode_to_json accepts.
bool is_known_type(const std::string& type);

// Adds the schema (full concatenated ros2msg text) and a "cdr" channel for
// message type `type` on `topic`; returns the channel id.
uint16_t add_ros2_channel(McapWriter& writer, const std::string& topic, const std::string& type);
template <class T>
uint16_t add_ros2_channel(McapWriter& writer, const std::string& topic) {
  return add_ros2_channel(writer, topic, ros_type_name<T>());
}

// Nanoseconds <-> builtin_interfaces/Time.
inline msg::Time time_from_ns(uint64_t ns) {
  return {static_cast<int32_t>(ns / 1000000000ull), static_cast<uint32_t>(ns % 1000000000ull)};
}
inline uint64_t time_to_ns(const msg::Time& t) {
  return static_cast<uint64_t>(t.sec) * 1000000000ull + t.nanosec;
}

}  // namespace sensvla::io
