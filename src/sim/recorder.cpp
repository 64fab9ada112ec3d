// MCAP output of a simulated sequence (see recorder.h).
#include "sim/recorder.h"

namespace sensvla::sim {
namespace {

struct TopicInfo {
  const char* name;
  const char* type;
};
constexpr TopicInfo kTopics[kTopicCount + 3] = {
    {"/sensors/lidar_front/points", "sensor_msgs/msg/PointCloud2"},
    {"/sensors/lidar_rear/points", "sensor_msgs/msg/PointCloud2"},
    {"/sensors/camera_front/image/compressed", "sensor_msgs/msg/CompressedImage"},
    {"/sensors/camera_rear/image/compressed", "sensor_msgs/msg/CompressedImage"},
    {"/sensors/camera_front/camera_info", "sensor_msgs/msg/CameraInfo"},
    {"/sensors/camera_rear/camera_info", "sensor_msgs/msg/CameraInfo"},
    {"/sensors/imu_front", "sensor_msgs/msg/Imu"},
    {"/sensors/imu_rear", "sensor_msgs/msg/Imu"},
    {"/sensors/imu_cab", "sensor_msgs/msg/Imu"},
    {"/vehicle/odom", "nav_msgs/msg/Odometry"},
    {"/vehicle/joints", "sensor_msgs/msg/JointState"},
    {"/vehicle/command", "sensvla_msgs/msg/LoaderCommand"},
    {"/tf_static", "tf2_msgs/msg/TFMessage"},
    {"/task/prompt", "std_msgs/msg/String"},
    {"/ground_truth/bev", "sensor_msgs/msg/Image"},
    {"/ground_truth/events", "std_msgs/msg/String"},  // kEvents
    {"/ground_truth/camera_front/labels", "sensor_msgs/msg/Image"},  // kLabelsFront
    {"/ground_truth/camera_rear/labels", "sensor_msgs/msg/Image"},   // kLabelsRear
};

}  // namespace

const char* topic_name(int topic) { return kTopics[topic].name; }
const char* topic_type(int topic) { return kTopics[topic].type; }

Recorder::Recorder(const std::string& path, io::WriterOptions options, bool events, bool camera_labels) {
  if (path.empty()) return;
  writer_ = std::make_unique<io::McapWriter>(path, options);
  for (int t = 0; t < kTopicCount + 3; ++t)
    if (t < kTopicCount || (t == kEvents && events) || (t > kEvents && camera_labels))
      channels_[t] = io::add_ros2_channel(*writer_, kTopics[t].name, kTopics[t].type);
}

void Recorder::flush(uint64_t up_to_ns) {
  while (!queue_.empty() && std::get<0>(queue_.begin()->first) <= up_to_ns) {
    auto node = queue_.extract(queue_.begin());
    const uint64_t log_ns = std::get<0>(node.key());
    const Pending& p = node.mapped();
    if (writer_) writer_->write_message(channels_[p.topic], log_ns, log_ns, p.data->data(), p.data->size());
    ++written_;
  }
}

void Recorder::write_metadata(const std::string& name, const std::map<std::string, std::string>& values) {
  if (writer_) writer_->write_metadata({name, io::StringMap(values.begin(), values.end())});
}

void Recorder::close() {
  flush(UINT64_MAX);
  if (writer_) writer_->close();
}

}  // namespace sensvla::sim
