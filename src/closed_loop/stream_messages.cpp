// Topic <-> stream mapping and message summaries (see stream_messages.h).
#include "closed_loop/stream_messages.h"

#include <cmath>
#include <cstring>
#include <vector>

#include "core/error.h"
#include "data/recording.h"
#include "io/image_codec.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"

namespace sensvla::loop {

using runtime::MessageSummary;
using runtime::StreamId;

std::optional<StreamId> stream_of_topic(const std::string& topic) {
  using T = data::Topics;
  for (int i = 0; i < T::kCameras; ++i)
    if (topic == T::camera_compressed[i] || topic == T::camera_raw[i])
      return i ? StreamId::CameraRear : StreamId::CameraFront;
  for (int i = 0; i < T::kLidars; ++i)
    if (topic == T::lidar[i]) return i ? StreamId::LidarRear : StreamId::LidarFront;
  constexpr StreamId imus[3] = {StreamId::ImuFront, StreamId::ImuRear, StreamId::ImuCab};
  for (int i = 0; i < T::kImus; ++i)
    if (topic == T::imu[i]) return imus[i];
  if (topic == T::odom) return StreamId::Odom;
  if (topic == T::joints) return StreamId::Joints;
  return std::nullopt;
}

const char* topic_of_stream(StreamId stream) {
  using T = data::Topics;
  switch (stream) {
    case StreamId::CameraFront: return T::camera_compressed[0];
    case StreamId::CameraRear: return T::camera_compressed[1];
    case StreamId::LidarFront: return T::lidar[0];
    case StreamId::LidarRear: return T::lidar[1];
    case StreamId::ImuFront: return T::imu[0];
    case StreamId::ImuRear: return T::imu[1];
    case StreamId::ImuCab: return T::imu[2];
    case StreamId::Odom: return T::odom;
    case StreamId::Joints: return T::joints;
  }
  return "";
}

struct MessageSummarizer::Buffers {
  io::RgbImage image;
  io::msg::PointCloud2 cloud;
  std::vector<double> values;
};

MessageSummarizer::MessageSummarizer() : buffers_(std::make_unique<Buffers>()) {}
MessageSummarizer::~MessageSummarizer() = default;

namespace {

int64_t stamp_of(const io::msg::Header& h) { return static_cast<int64_t>(io::time_to_ns(h.stamp)); }

void push3(std::vector<double>& v, double a, double b, double c) { v.insert(v.end(), {a, b, c}); }

}  // namespace

SummaryResult MessageSummarizer::summarize(StreamId stream, const uint8_t* data, size_t size, bool raw_image) {
  Buffers& b = *buffers_;
  SummaryResult r;
  r.summary.stream = stream;
  try {
    switch (runtime::stream_kind(stream)) {
      case runtime::StreamKind::Camera: {
        if (raw_image) {
          const auto m = io::decode<io::msg::Image>(data, size);
          if (m.encoding != "rgb8" || m.step < 3 * m.width || m.data.size() < size_t{m.step} * m.height)
            throw_bad_input("Image: expected rgb8 with step >= 3*width");
          r.summary = runtime::camera_summary(stream, stamp_of(m.header), m.data.data(), m.height, m.width, m.step);
        } else {
          const auto m = io::decode<io::msg::CompressedImage>(data, size);
          io::decode_jpeg_into(m.data.data(), m.data.size(), topic_of_stream(stream), &b.image);
          r.summary = runtime::camera_summary(stream, stamp_of(m.header), b.image.pixels.data(), b.image.height,
                                              b.image.width, int64_t{b.image.width} * 3);
        }
        break;
      }
      case runtime::StreamKind::Lidar: {
        io::decode_into(data, size, &b.cloud);
        io::PointCloudView view(b.cloud);  // validates the layout against the data
        const auto& f = b.cloud.fields;
        const int x = view.require_field("x"), y = view.require_field("y"), z = view.require_field("z");
        const size_t xyz = f[x].offset;
        const int order[3] = {x, y, z};
        for (size_t j = 0; j < 3; ++j)
          if (f[order[j]].datatype != io::msg::PointField::FLOAT32 || f[order[j]].offset != xyz + 4 * j)
            throw_bad_input("PointCloud2: expected float32 x, y, z at consecutive offsets");
        const size_t n = view.size();
        r.summary = runtime::lidar_summary(stream, stamp_of(b.cloud.header), b.cloud.data.data(), n, b.cloud.point_step, xyz);
        break;
      }
      case runtime::StreamKind::Imu: {
        const auto m = io::decode<io::msg::Imu>(data, size);
        b.values.clear();
        push3(b.values, m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z);
        push3(b.values, m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z);
        b.values.insert(b.values.end(), {m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w});
        r.summary = runtime::numeric_summary(stream, stamp_of(m.header), b.values.data(), b.values.size(), false);
        break;
      }
      case runtime::StreamKind::Odom: {
        const auto m = io::decode<io::msg::Odometry>(data, size);
        const auto& p = m.pose.pose;
        const auto& t = m.twist.twist;
        b.values.clear();
        push3(b.values, p.position.x, p.position.y, p.position.z);
        b.values.insert(b.values.end(), {p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w});
        push3(b.values, t.linear.x, t.linear.y, t.linear.z);
        push3(b.values, t.angular.x, t.angular.y, t.angular.z);
        const bool rest = !(std::fabs(t.linear.x) >= 0.05);
        r.summary = runtime::numeric_summary(stream, stamp_of(m.header), b.values.data(), b.values.size(), rest);
        r.summary.vx = t.linear.x;
        break;
      }
      case runtime::StreamKind::Joints: {
        const auto m = io::decode<io::msg::JointState>(data, size);
        b.values.assign(m.position.begin(), m.position.end());
        b.values.insert(b.values.end(), m.velocity.begin(), m.velocity.end());
        double articulation = std::nan("");
        for (size_t k = 0; k < m.name.size() && k < m.position.size(); ++k)
          if (m.name[k] == "articulation") articulation = m.position[k];
        double speed = 0;
        for (double v : m.velocity) speed = std::max(speed, std::fabs(v));
        // Joints at rest legitimately repeat (watchdog.h): no freeze check then.
        const bool rest = !(speed >= 1e-3);
        r.summary = runtime::numeric_summary(stream, stamp_of(m.header), b.values.data(), b.values.size(), rest);
        r.summary.articulation = articulation;
        break;
      }
    }
  } catch (const Error& e) {
    r.decoded = false;
    r.error = e.what();
    r.summary.finite = false;
    r.summary.content_hash = 0;
  }
  return r;
}

}  // namespace sensvla::loop
