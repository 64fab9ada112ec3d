// The two ROS 2 message types the runtime publishes besides its command
// (SPEC §10): /runtime/status (diagnostic_msgs/msg/DiagnosticArray) and
// /policy/path (nav_msgs/msg/Path), with the same encode / decode /
// decode_into / to_json / ros_type_name entry points as the SPEC §2 types of
// ros_messages.h (explicit specialisations of its templates).
//
// Field names and order are those of the ROS 2 interface packages (Humble
// and later); the .msg texts for MCAP schemas are in msg_definitions.cpp.
// diagnostic_msgs' `byte` is one unsigned byte on the wire (IDL octet).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "io/ros_messages.h"

namespace sensvla::io {
namespace msg {

struct KeyValue {
  std::string key, value;
};
struct DiagnosticStatus {
  enum : uint8_t { OK = 0, WARN = 1, ERROR = 2, STALE = 3 };
  uint8_t level = OK;
  std::string name;         // "sensvla/runtime"
  std::string message;      // the mode
  std::string hardware_id;
  std::vector<KeyValue> values;
};
struct DiagnosticArray {
  Header header;
  std::vector<DiagnosticStatus> status;
};
struct PoseStamped {
  Header header;
  Pose pose;
};
struct Path {
  Header header;  // frame of every pose (base_link for /policy/path)
  std::vector<PoseStamped> poses;
};

}  // namespace msg

#define SENSVLA_DECLARE_ROS_MESSAGE(Type)                                  \
  template <>                                                              \
  const char* ros_type_name<Type>();                                       \
  template <>                                                              \
  std::vector<uint8_t> encode<Type>(const Type& message, bool big_endian); \
  template <>                                                              \
  Type decode<Type>(const uint8_t* data, size_t size);                     \
  template <>                                                              \
  void decode_into<Type>(const uint8_t* data, size_t size, Type* message); \
  template <>                                                              \
  nlohmann::json to_json<Type>(const Type& message);

SENSVLA_DECLARE_ROS_MESSAGE(msg::DiagnosticArray)
SENSVLA_DECLARE_ROS_MESSAGE(msg::Path)
#undef SENSVLA_DECLARE_ROS_MESSAGE

}  // namespace sensvla::io
