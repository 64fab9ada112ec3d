// CDR encode/decode and JSON views of the message structs. Each type has one
// put() and one get() that list its fields in definition order; nested types
// reuse the same functions, so alignment is Fast-CDR's business throughout.
#include "io/ros_messages.h"

#include <fastcdr/exceptions/NotEnoughMemoryException.h>

#include "core/error.h"
#include "io/cdr.h"
#include "io/mcap_writer.h"
#include "io/msg_definitions.h"

namespace sensvla::io {

using nlohmann::json;

namespace {

// io::Header (the MCAP record) would clash with a using-directive.
using msg::CameraInfo, msg::CompressedImage, msg::Header, msg::Image, msg::Imu, msg::JointState,
    msg::LoaderCommand, msg::Odometry, msg::Point, msg::PointCloud2, msg::PointField, msg::Pose, msg::Quaternion,
    msg::String, msg::TFMessage, msg::Time, msg::Transform, msg::TransformStamped, msg::Twist, msg::Vector3;

// ---- CDR -----------------------------------------------------------------

void put(CdrWriter& w, const Time& m) {
  w.write(m.sec);
  w.write(m.nanosec);
}
void get(CdrReader& r, Time& m) {
  r.read(m.sec, "stamp.sec");
  r.read(m.nanosec, "stamp.nanosec");
}
void put(CdrWriter& w, const Header& m) {
  put(w, m.stamp);
  w.write(m.frame_id);
}
void get(CdrReader& r, Header& m) {
  get(r, m.stamp);
  r.read(m.frame_id, "header.frame_id");
}
void put(CdrWriter& w, const String& m) { w.write(m.data); }
void get(CdrReader& r, String& m) { r.read(m.data, "data"); }

template <class V>
void put_xyz(CdrWriter& w, const V& m) {
  w.write(m.x);
  w.write(m.y);
  w.write(m.z);
}
template <class V>
void get_xyz(CdrReader& r, V& m, const char* field) {
  r.read(m.x, field);
  r.read(m.y, field);
  r.read(m.z, field);
}
void put(CdrWriter& w, const Vector3& m) { put_xyz(w, m); }
void put(CdrWriter& w, const Point& m) { put_xyz(w, m); }
void put(CdrWriter& w, const Quaternion& m) {
  put_xyz(w, m);
  w.write(m.w);
}
void get(CdrReader& r, Quaternion& m, const char* field) {
  get_xyz(r, m, field);
  r.read(m.w, field);
}
void put(CdrWriter& w, const Pose& m) {
  put(w, m.position);
  put(w, m.orientation);
}
void get(CdrReader& r, Pose& m) {
  get_xyz(r, m.position, "pose.position");
  get(r, m.orientation, "pose.orientation");
}
void put(CdrWriter& w, const Twist& m) {
  put(w, m.linear);
  put(w, m.angular);
}
void get(CdrReader& r, Twist& m) {
  get_xyz(r, m.linear, "twist.linear");
  get_xyz(r, m.angular, "twist.angular");
}
void put(CdrWriter& w, const Transform& m) {
  put(w, m.translation);
  put(w, m.rotation);
}
void get(CdrReader& r, Transform& m) {
  get_xyz(r, m.translation, "transform.translation");
  get(r, m.rotation, "transform.rotation");
}
void put(CdrWriter& w, const TransformStamped& m) {
  put(w, m.header);
  w.write(m.child_frame_id);
  put(w, m.transform);
}
void get(CdrReader& r, TransformStamped& m) {
  get(r, m.header);
  r.read(m.child_frame_id, "child_frame_id");
  get(r, m.transform);
}
void put(CdrWriter& w, const TFMessage& m) {
  w.write_sequence_length(m.transforms.size());
  for (const auto& t : m.transforms) put(w, t);
}
void get(CdrReader& r, TFMessage& m) {
  // Smallest TransformStamped: header (4 + 4 + 4) + frame id (4) + 7 doubles.
  m.transforms.resize(r.sequence_length("transforms", 16 + 56));
  for (auto& t : m.transforms) get(r, t);
}
void put(CdrWriter& w, const PointField& m) {
  w.write(m.name);
  w.write(m.offset);
  w.write(m.datatype);
  w.write(m.count);
}
void get(CdrReader& r, PointField& m) {
  r.read(m.name, "fields.name");
  r.read(m.offset, "fields.offset");
  r.read(m.datatype, "fields.datatype");
  r.read(m.count, "fields.count");
}
void put(CdrWriter& w, const PointCloud2& m) {
  put(w, m.header);
  w.write(m.height);
  w.write(m.width);
  w.write_sequence_length(m.fields.size());
  for (const auto& f : m.fields) put(w, f);
  w.write(m.is_bigendian);
  w.write(m.point_step);
  w.write(m.row_step);
  w.write(m.data);
  w.write(m.is_dense);
}
void get(CdrReader& r, PointCloud2& m) {
  get(r, m.header);
  r.read(m.height, "height");
  r.read(m.width, "width");
  m.fields.resize(r.sequence_length("fields", 4 + 4 + 1 + 4));
  for (auto& f : m.fields) get(r, f);
  r.read(m.is_bigendian, "is_bigendian");
  r.read(m.point_step, "point_step");
  r.read(m.row_step, "row_step");
  r.read(m.data, "data");
  r.read(m.is_dense, "is_dense");
}
void put(CdrWriter& w, const CompressedImage& m) {
  put(w, m.header);
  w.write(m.format);
  w.write(m.data);
}
void get(CdrReader& r, CompressedImage& m) {
  get(r, m.header);
  r.read(m.format, "format");
  r.read(m.data, "data");
}
void put(CdrWriter& w, const Image& m) {
  put(w, m.header);
  w.write(m.height);
  w.write(m.width);
  w.write(m.encoding);
  w.write(m.is_bigendian);
  w.write(m.step);
  w.write(m.data);
}
void get(CdrReader& r, Image& m) {
  get(r, m.header);
  r.read(m.height, "height");
  r.read(m.width, "width");
  r.read(m.encoding, "encoding");
  r.read(m.is_bigendian, "is_bigendian");
  r.read(m.step, "step");
  r.read(m.data, "data");
}
void put(CdrWriter& w, const CameraInfo& m) {
  put(w, m.header);
  w.write(m.height);
  w.write(m.width);
  w.write(m.distortion_model);
  w.write(m.d);
  w.write(m.k);
  w.write(m.r);
  w.write(m.p);
  w.write(m.binning_x);
  w.write(m.binning_y);
  w.write(m.roi.x_offset);
  w.write(m.roi.y_offset);
  w.write(m.roi.height);
  w.write(m.roi.width);
  w.write(m.roi.do_rectify);
}
void get(CdrReader& r, CameraInfo& m) {
  get(r, m.header);
  r.read(m.height, "height");
  r.read(m.width, "width");
  r.read(m.distortion_model, "distortion_model");
  r.read(m.d, "d");
  r.read(m.k, "k");
  r.read(m.r, "r");
  r.read(m.p, "p");
  r.read(m.binning_x, "binning_x");
  r.read(m.binning_y, "binning_y");
  r.read(m.roi.x_offset, "roi.x_offset");
  r.read(m.roi.y_offset, "roi.y_offset");
  r.read(m.roi.height, "roi.height");
  r.read(m.roi.width, "roi.width");
  r.read(m.roi.do_rectify, "roi.do_rectify");
}
void put(CdrWriter& w, const Imu& m) {
  put(w, m.header);
  put(w, m.orientation);
  w.write(m.orientation_covariance);
  put(w, m.angular_velocity);
  w.write(m.angular_velocity_covariance);
  put(w, m.linear_acceleration);
  w.write(m.linear_acceleration_covariance);
}
void get(CdrReader& r, Imu& m) {
  get(r, m.header);
  get(r, m.orientation, "orientation");
  r.read(m.orientation_covariance, "orientation_covariance");
  get_xyz(r, m.angular_velocity, "angular_velocity");
  r.read(m.angular_velocity_covariance, "angular_velocity_covariance");
  get_xyz(r, m.linear_acceleration, "linear_acceleration");
  r.read(m.linear_acceleration_covariance, "linear_acceleration_covariance");
}
void put(CdrWriter& w, const JointState& m) {
  put(w, m.header);
  w.write(m.name);
  w.write(m.position);
  w.write(m.velocity);
  w.write(m.effort);
}
void get(CdrReader& r, JointState& m) {
  get(r, m.header);
  r.read(m.name, "name");
  r.read(m.position, "position");
  r.read(m.velocity, "velocity");
  r.read(m.effort, "effort");
}
void put(CdrWriter& w, const Odometry& m) {
  put(w, m.header);
  w.write(m.child_frame_id);
  put(w, m.pose.pose);
  w.write(m.pose.covariance);
  put(w, m.twist.twist);
  w.write(m.twist.covariance);
}
void get(CdrReader& r, Odometry& m) {
  get(r, m.header);
  r.read(m.child_frame_id, "child_frame_id");
  get(r, m.pose.pose);
  r.read(m.pose.covariance, "pose.covariance");
  get(r, m.twist.twist);
  r.read(m.twist.covariance, "twist.covariance");
}
void put(CdrWriter& w, const LoaderCommand& m) {
  put(w, m.header);
  w.write(m.vx);
  w.write(m.articulation);
  w.write(m.boom_rate);
  w.write(m.bucket_rate);
}
void get(CdrReader& r, LoaderCommand& m) {
  get(r, m.header);
  r.read(m.vx, "vx");
  r.read(m.articulation, "articulation");
  r.read(m.boom_rate, "boom_rate");
  r.read(m.bucket_rate, "bucket_rate");
}

// ---- JSON (rosmsg2-serialization's shape) ----------------------------------

json j(const Time& m) { return {{"sec", m.sec}, {"nanosec", m.nanosec}}; }
json j(const Header& m) { return {{"stamp", j(m.stamp)}, {"frame_id", m.frame_id}}; }
json j(const String& m) { return {{"data", m.data}}; }
json j(const Vector3& m) { return {{"x", m.x}, {"y", m.y}, {"z", m.z}}; }
json j(const Point& m) { return {{"x", m.x}, {"y", m.y}, {"z", m.z}}; }
json j(const Quaternion& m) { return {{"x", m.x}, {"y", m.y}, {"z", m.z}, {"w", m.w}}; }
json j(const Pose& m) { return {{"position", j(m.position)}, {"orientation", j(m.orientation)}}; }
json j(const Twist& m) { return {{"linear", j(m.linear)}, {"angular", j(m.angular)}}; }
json j(const Transform& m) { return {{"translation", j(m.translation)}, {"rotation", j(m.rotation)}}; }
json j(const TransformStamped& m) {
  return {{"header", j(m.header)}, {"child_frame_id", m.child_frame_id}, {"transform", j(m.transform)}};
}
json j(const TFMessage& m) {
  json list = json::array();
  for (const auto& t : m.transforms) list.push_back(j(t));
  return {{"transforms", list}};
}
json j(const PointField& m) {
  return {{"name", m.name}, {"offset", m.offset}, {"datatype", m.datatype}, {"count", m.count}};
}
json j(const PointCloud2& m) {
  json fields = json::array();
  for (const auto& f : m.fields) fields.push_back(j(f));
  return {{"header", j(m.header)},         {"height", m.height},         {"width", m.width},
          {"fields", fields},              {"is_bigendian", m.is_bigendian}, {"point_step", m.point_step},
          {"row_step", m.row_step},        {"data", m.data},             {"is_dense", m.is_dense}};
}
json j(const CompressedImage& m) { return {{"header", j(m.header)}, {"format", m.format}, {"data", m.data}}; }
json j(const Image& m) {
  return {{"header", j(m.header)},     {"height", m.height}, {"width", m.width}, {"encoding", m.encoding},
          {"is_bigendian", m.is_bigendian}, {"step", m.step},     {"data", m.data}};
}
json j(const CameraInfo& m) {
  json roi = {{"x_offset", m.roi.x_offset},
              {"y_offset", m.roi.y_offset},
              {"height", m.roi.height},
              {"width", m.roi.width},
              {"do_rectify", m.roi.do_rectify}};
  return {{"header", j(m.header)}, {"height", m.height},       {"width", m.width},
          {"distortion_model", m.distortion_model}, {"d", m.d}, {"k", m.k},
          {"r", m.r},              {"p", m.p},                 {"binning_x", m.binning_x},
          {"binning_y", m.binning_y}, {"roi", roi}};
}
json j(const Imu& m) {
  return {{"header", j(m.header)},
          {"orientation", j(m.orientation)},
          {"orientation_covariance", m.orientation_covariance},
          {"angular_velocity", j(m.angular_velocity)},
          {"angular_velocity_covariance", m.angular_velocity_covariance},
          {"linear_acceleration", j(m.linear_acceleration)},
          {"linear_acceleration_covariance", m.linear_acceleration_covariance}};
}
json j(const JointState& m) {
  return {{"header", j(m.header)}, {"name", m.name}, {"position", m.position}, {"velocity", m.velocity},
          {"effort", m.effort}};
}
json j(const Odometry& m) {
  return {{"header", j(m.header)},
          {"child_frame_id", m.child_frame_id},
          {"pose", {{"pose", j(m.pose.pose)}, {"covariance", m.pose.covariance}}},
          {"twist", {{"twist", j(m.twist.twist)}, {"covariance", m.twist.covariance}}}};
}
json j(const LoaderCommand& m) {
  return {{"header", j(m.header)}, {"vx", m.vx}, {"articulation", m.articulation}, {"boom_rate", m.boom_rate},
          {"bucket_rate", m.bucket_rate}};
}

// Capacity guesses for the first encoding attempt: the bulk payload plus
// room for headers; a wrong guess only costs a retry.
template <class T>
size_t capacity_hint(const T&) {
  return 512;
}
size_t capacity_hint(const PointCloud2& m) { return m.data.size() + 64 * m.fields.size() + 256; }
size_t capacity_hint(const CompressedImage& m) { return m.data.size() + 256; }
size_t capacity_hint(const Image& m) { return m.data.size() + 256; }
size_t capacity_hint(const TFMessage& m) { return 256 + 160 * m.transforms.size(); }
// Two 6 x 6 covariances and the pose and twist: 85 doubles (680 bytes),
// beyond the default guess, so every odometry message was encoded twice
// with an exception between (2.2 -> 0.3 us an encode on the dev VM).
size_t capacity_hint(const Odometry& m) { return 768 + m.header.frame_id.size() + m.child_frame_id.size(); }
size_t capacity_hint(const String& m) { return 64 + m.data.size(); }
size_t capacity_hint(const JointState& m) {
  return 256 + 40 * (m.name.size() + m.position.size() + m.velocity.size() + m.effort.size());
}

template <class T>
std::vector<uint8_t> encode_with_retry(const T& message, bool big_endian) {
  size_t capacity = capacity_hint(message);
  for (;;) {
    CdrWriter w(big_endian, capacity);
    try {
      put(w, message);
      return w.take();
    } catch (const eprosima::fastcdr::exception::NotEnoughMemoryException&) {
      capacity *= 2;
    }
  }
}

}  // namespace

#define SENSVLA_ROS_MESSAGE(Type, name)                                         \
  template <>                                                                   \
  const char* ros_type_name<Type>() {                                           \
    return name;                                                                \
  }                                                                             \
  template <>                                                                   \
  std::vector<uint8_t> encode<Type>(const Type& message, bool big_endian) {     \
    return encode_with_retry(message, big_endian);                              \
  }                                                                             \
  template <>                                                                   \
  void decode_into<Type>(const uint8_t* data, size_t size, Type* message) {     \
    CdrReader r(data, size, name);                                              \
    get(r, *message);                                                           \
  }                                                                             \
  template <>                                                                   \
  Type decode<Type>(const uint8_t* data, size_t size) {                         \
    Type message;                                                               \
    decode_into(data, size, &message);                                          \
    return message;                                                             \
  }                                                                             \
  template <>                                                                   \
  json to_json<Type>(const Type& message) {                                     \
    return j(message);                                                          \
  }

// The types a channel can carry (nested-only types have no entry).
#define SENSVLA_ALL_ROS_MESSAGES(X)                              \
  X(msg::String, "std_msgs/msg/String")                          \
  X(msg::Header, "std_msgs/msg/Header")                          \
  X(msg::PointCloud2, "sensor_msgs/msg/PointCloud2")             \
  X(msg::CompressedImage, "sensor_msgs/msg/CompressedImage")     \
  X(msg::Image, "sensor_msgs/msg/Image")                         \
  X(msg::CameraInfo, "sensor_msgs/msg/CameraInfo")               \
  X(msg::Imu, "sensor_msgs/msg/Imu")                             \
  X(msg::JointState, "sensor_msgs/msg/JointState")               \
  X(msg::Odometry, "nav_msgs/msg/Odometry")                      \
  X(msg::TransformStamped, "geometry_msgs/msg/TransformStamped") \
  X(msg::TFMessage, "tf2_msgs/msg/TFMessage")                    \
  X(msg::LoaderCommand, "sensvla_msgs/msg/LoaderCommand")

SENSVLA_ALL_ROS_MESSAGES(SENSVLA_ROS_MESSAGE)

// Time is a top-level type too (builtin_interfaces/msg/Time), handy in tests.
SENSVLA_ROS_MESSAGE(msg::Time, "builtin_interfaces/msg/Time")

json decode_to_json(const std::string& type, const uint8_t* data, size_t size) {
  const std::string full = full_type_name(type);
#define SENSVLA_DECODE_CASE(Type, name) \
  if (full == name) return j(decode<Type>(data, size));
  SENSVLA_ALL_ROS_MESSAGES(SENSVLA_DECODE_CASE)
#undef SENSVLA_DECODE_CASE
  if (full == "builtin_interfaces/msg/Time") return j(decode<msg::Time>(data, size));
  throw_bad_input("cannot decode messages of type '" + type + "': not one of the types of SPEC 2");
}

bool is_known_type(const std::string& type) {
  const std::string full = full_type_name(type);
#define SENSVLA_KNOWN_CASE(Type, name) \
  if (full == name) return true;
  SENSVLA_ALL_ROS_MESSAGES(SENSVLA_KNOWN_CASE)
#undef SENSVLA_KNOWN_CASE
  return full == "builtin_interfaces/msg/Time";
}

uint16_t add_ros2_channel(McapWriter& writer, const std::string& topic, const std::string& type) {
  const std::string full = full_type_name(type);
  uint16_t schema = writer.add_schema(full, "ros2msg", ros2msg_schema(full));
  return writer.add_channel(schema, topic, "cdr");
}

}  // namespace sensvla::io
