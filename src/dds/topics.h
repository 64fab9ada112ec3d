// ROS 2's wire conventions over DDS (SPEC §11) and the topics sensvla
// speaks, with their types and QoS.
//
//   ROS 2                           DDS
//   topic  /sensors/imu_front       rt/sensors/imu_front
//   type   sensor_msgs/msg/Imu      sensor_msgs::msg::dds_::Imu_
//   payload                         plain CDR (XCDR1) with the 4-byte
//                                   encapsulation, exactly io::encode()'s bytes
//   domain ROS_DOMAIN_ID (default 0)
//
// QoS classes (SPEC §11, and the decisions for the topics it leaves open,
// docs/dds.md):
//   sensor      best-effort, volatile, keep-last 5    cameras, lidars, IMUs,
//                                                     odometry, joints, camera
//                                                     info, ground truth images
//   command     reliable, volatile, keep-last 1       /vehicle/command
//   status      reliable, volatile, keep-last 10      /runtime/status, /ground_truth/events
//   latched     reliable, transient-local, keep-last 1   /tf_static, /task/prompt
//   path        reliable, volatile, keep-last 1       /policy/path
// A reliable writer also serves best-effort readers, so the reliable
// classes never lock out a ROS 2 tool that subscribes best-effort.
// Torch-free and Fast DDS-free.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace sensvla::dds {

// "/a/b" -> "rt/a/b". BadInput for a name that is not an absolute ROS topic
// (empty, no leading '/', a trailing '/', "//", characters outside [A-Za-z0-9_/]).
std::string dds_topic_name(const std::string& ros_topic);
// "pkg/msg/T" (or "pkg/T") -> "pkg::msg::dds_::T_". BadInput otherwise.
std::string dds_type_name(const std::string& ros_type);
// "pkg::msg::dds_::T_" -> "pkg/msg/T"; "" when the name is not of that shape.
std::string ros_type_from_dds(const std::string& dds_type);

// The DDS domain: ROS_DOMAIN_ID when set and not empty, else 0. BadInput for
// a value that is not an integer in [0, 232] (the RTPS port mapping puts the
// ports of higher domains past 65535).
int domain_from_environment();
// `domain` when >= 0 (checked against [0, 232]), else domain_from_environment().
int resolve_domain(int domain);
inline constexpr int kMaxDomainId = 232;

enum class Reliability : uint8_t { BestEffort, Reliable };
enum class Durability : uint8_t { Volatile, TransientLocal };

struct Qos {
  Reliability reliability = Reliability::BestEffort;
  Durability durability = Durability::Volatile;
  int depth = 5;  // keep-last history depth
  bool operator==(const Qos& o) const {
    return reliability == o.reliability && durability == o.durability && depth == o.depth;
  }
};

inline constexpr Qos kSensorQos{Reliability::BestEffort, Durability::Volatile, 5};
inline constexpr Qos kCommandQos{Reliability::Reliable, Durability::Volatile, 1};
inline constexpr Qos kStatusQos{Reliability::Reliable, Durability::Volatile, 10};
inline constexpr Qos kLatchedQos{Reliability::Reliable, Durability::TransientLocal, 1};
inline constexpr Qos kPathQos{Reliability::Reliable, Durability::Volatile, 1};

// "best_effort/volatile/5" — for logs and JSON.
std::string to_string(const Qos& qos);

struct TopicSpec {
  std::string topic;  // ROS name, "/vehicle/command"
  std::string type;   // ROS type, "sensvla_msgs/msg/LoaderCommand"
  Qos qos;
};

// Every SPEC §2 topic (with the raw camera alternative /sensors/camera_*/image
// of data/recording.h), /runtime/status and /policy/path, in SPEC order.
const std::vector<TopicSpec>& known_topics();
// The entry of a known topic, or nullptr.
const TopicSpec* find_known_topic(const std::string& topic);
// A known topic's spec; for another topic, `type` (required then) with the
// sensor QoS. A type given for a known topic must be its own (BadInput otherwise).
TopicSpec topic_spec(const std::string& topic, const std::string& type = "");

// The topics the node publishes (SPEC §11): /vehicle/command,
// /runtime/status, /policy/path. A bridge leaves them to the node.
bool is_node_output(const std::string& topic);

}  // namespace sensvla::dds
