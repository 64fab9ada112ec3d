// ROS 2 name mangling, the domain id and the topic table (topics.h).
#include "dds/topics.h"

#include <cctype>
#include <cstdlib>

#include "core/error.h"
#include "io/msg_definitions.h"

namespace sensvla::dds {

namespace {

bool is_name_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

// Tokens of a '/'-separated name: non-empty, [A-Za-z0-9_], not starting with a digit.
bool valid_tokens(const std::string& name, size_t begin) {
  size_t start = begin;
  for (size_t i = begin; i <= name.size(); ++i) {
    if (i == name.size() || name[i] == '/') {
      if (i == start || std::isdigit(static_cast<unsigned char>(name[start]))) return false;
      start = i + 1;
    } else if (!is_name_char(name[i])) {
      return false;
    }
  }
  return true;
}

}  // namespace

std::string dds_topic_name(const std::string& ros_topic) {
  if (ros_topic.size() < 2 || ros_topic[0] != '/' || !valid_tokens(ros_topic, 1)) {
    throw_bad_input("topic '" + ros_topic +
                    "': expected an absolute ROS 2 topic name such as /sensors/imu_front "
                    "(tokens of [A-Za-z0-9_] separated by '/', none empty or starting with a digit)");
  }
  return "rt" + ros_topic;
}

std::string dds_type_name(const std::string& ros_type) {
  const std::string full = io::full_type_name(ros_type);
  const size_t msg = full.find("/msg/");
  if (msg == std::string::npos || full.find('/', msg + 5) != std::string::npos || !valid_tokens(full, 0)) {
    throw_bad_input("message type '" + ros_type + "': expected pkg/msg/Type or pkg/Type");
  }
  return full.substr(0, msg) + "::msg::dds_::" + full.substr(msg + 5) + "_";
}

std::string ros_type_from_dds(const std::string& dds_type) {
  const std::string mid = "::msg::dds_::";
  const size_t at = dds_type.find(mid);
  if (at == std::string::npos || at == 0 || dds_type.size() < at + mid.size() + 2 || dds_type.back() != '_') return "";
  const std::string pkg = dds_type.substr(0, at);
  const std::string name = dds_type.substr(at + mid.size(), dds_type.size() - at - mid.size() - 1);
  if (pkg.find(':') != std::string::npos || name.find(':') != std::string::npos) return "";
  return pkg + "/msg/" + name;
}

int resolve_domain(int domain) {
  if (domain < 0) return domain_from_environment();
  if (domain > kMaxDomainId) {
    throw_bad_input("DDS domain " + std::to_string(domain) + ": expected 0.." + std::to_string(kMaxDomainId));
  }
  return domain;
}

int domain_from_environment() {
  const char* env = std::getenv("ROS_DOMAIN_ID");
  if (env == nullptr || *env == '\0') return 0;
  char* end = nullptr;
  const long v = std::strtol(env, &end, 10);
  if (*end != '\0' || v < 0 || v > kMaxDomainId) {
    throw_bad_input(std::string("ROS_DOMAIN_ID='") + env + "': expected an integer 0.." + std::to_string(kMaxDomainId));
  }
  return static_cast<int>(v);
}

std::string to_string(const Qos& qos) {
  return std::string(qos.reliability == Reliability::Reliable ? "reliable" : "best_effort") + "/" +
         (qos.durability == Durability::TransientLocal ? "transient_local" : "volatile") + "/" +
         std::to_string(qos.depth);
}

const std::vector<TopicSpec>& known_topics() {
  static const std::vector<TopicSpec> topics = {
      {"/sensors/lidar_front/points", "sensor_msgs/msg/PointCloud2", kSensorQos},
      {"/sensors/lidar_rear/points", "sensor_msgs/msg/PointCloud2", kSensorQos},
      {"/sensors/camera_front/image/compressed", "sensor_msgs/msg/CompressedImage", kSensorQos},
      {"/sensors/camera_rear/image/compressed", "sensor_msgs/msg/CompressedImage", kSensorQos},
      {"/sensors/camera_front/image", "sensor_msgs/msg/Image", kSensorQos},
      {"/sensors/camera_rear/image", "sensor_msgs/msg/Image", kSensorQos},
      {"/sensors/camera_front/camera_info", "sensor_msgs/msg/CameraInfo", kSensorQos},
      {"/sensors/camera_rear/camera_info", "sensor_msgs/msg/CameraInfo", kSensorQos},
      {"/sensors/imu_front", "sensor_msgs/msg/Imu", kSensorQos},
      {"/sensors/imu_rear", "sensor_msgs/msg/Imu", kSensorQos},
      {"/sensors/imu_cab", "sensor_msgs/msg/Imu", kSensorQos},
      {"/vehicle/odom", "nav_msgs/msg/Odometry", kSensorQos},
      {"/vehicle/joints", "sensor_msgs/msg/JointState", kSensorQos},
      {"/vehicle/command", "sensvla_msgs/msg/LoaderCommand", kCommandQos},
      {"/tf_static", "tf2_msgs/msg/TFMessage", kLatchedQos},
      {"/task/prompt", "std_msgs/msg/String", kLatchedQos},
      {"/ground_truth/bev", "sensor_msgs/msg/Image", kSensorQos},
      {"/ground_truth/camera_front/labels", "sensor_msgs/msg/Image", kSensorQos},
      {"/ground_truth/camera_rear/labels", "sensor_msgs/msg/Image", kSensorQos},
      {"/ground_truth/events", "std_msgs/msg/String", kStatusQos},
      {"/runtime/status", "diagnostic_msgs/msg/DiagnosticArray", kStatusQos},
      {"/policy/path", "nav_msgs/msg/Path", kPathQos},
  };
  return topics;
}

const TopicSpec* find_known_topic(const std::string& topic) {
  for (const auto& t : known_topics()) {
    if (t.topic == topic) return &t;
  }
  return nullptr;
}

TopicSpec topic_spec(const std::string& topic, const std::string& type) {
  dds_topic_name(topic);  // validates the name
  if (const TopicSpec* known = find_known_topic(topic)) {
    if (!type.empty() && io::full_type_name(type) != known->type) {
      throw_bad_input("topic " + topic + " carries " + known->type + " (SPEC 2), not " + type);
    }
    return *known;
  }
  if (type.empty()) {
    throw_bad_input("topic " + topic + " is not a SPEC topic: give its type as " + topic + "=pkg/msg/Type");
  }
  dds_type_name(type);  // validates the type
  return {topic, io::full_type_name(type), kSensorQos};
}

bool is_node_output(const std::string& topic) {
  return topic == "/vehicle/command" || topic == "/runtime/status" || topic == "/policy/path";
}

}  // namespace sensvla::dds
