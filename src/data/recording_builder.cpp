// Decoding messages into a Recording one at a time (see recording_builder.h).
#include "data/recording_builder.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <vector>

#include "core/error.h"
#include "io/cdr.h"
#include "io/image_codec.h"
#include "io/mcap_reader.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"

namespace sensvla::data {

struct RecordingBuilder::Incoming {
  const std::string& topic;
  uint64_t log_time;
  uint32_t sequence;
  const uint8_t* data;
  size_t size;
  const std::string& path;
  const char* label;  // "offset" (a file) or "log time" (live)
  uint64_t at;
  std::string where() const { return path + ": " + label + " " + std::to_string(at); }
};

namespace {

int64_t stamp_of(const io::msg::Header& h) { return static_cast<int64_t>(io::time_to_ns(h.stamp)); }

// The std_msgs/Header that opens a heavy message, without decoding the rest.
io::msg::Header read_header_prefix(const uint8_t* data, size_t size, const char* type) {
  io::CdrReader cdr(data, size, type);
  io::msg::Header h;
  cdr.read(h.stamp.sec, "header.stamp.sec");
  cdr.read(h.stamp.nanosec, "header.stamp.nanosec");
  cdr.read(h.frame_id, "header.frame_id");
  return h;
}

// Non-finite values would poison statistics and poses: such a message is
// dropped with a problem line instead.
void require_finite(std::initializer_list<double> values, const char* what) {
  for (double v : values)
    if (!std::isfinite(v)) throw_bad_input(std::string(what) + ": non-finite value");
}

Pose pose_of(const io::msg::Transform& t) {
  return {normalized({t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z}),
          {t.translation.x, t.translation.y, t.translation.z}};
}

// Chains /tf_static edges up to base_link; a cycle or a dangling parent
// leaves the frame unresolved.
void resolve_frames(Recording& r, const std::map<std::string, std::pair<std::string, Pose>>& tf) {
  r.frames.clear();
  r.frames["base_link"] = Pose{};
  for (const auto& [child, edge] : tf) {
    Pose pose = edge.second;
    std::string parent = edge.first;
    for (size_t hops = 0; hops <= tf.size() && parent != "base_link"; ++hops) {
      auto it = tf.find(parent);
      if (it == tf.end()) break;
      pose = compose(it->second.second, pose);
      parent = it->second.first;
    }
    if (parent == "base_link") r.frames[child] = pose;
  }
}

std::string calibration_problem(const Recording& r, const std::array<std::set<std::string>, Topics::kImus>& imu_frames) {
  std::vector<std::pair<std::string, std::string>> needed;  // (what, frame)
  for (int i = 0; i < Topics::kCameras; ++i) {
    if (!r.camera[i].size()) continue;  // a missing camera is the camera rule's, not calibration's
    if (!r.camera_info[i]) return std::string("no CameraInfo on ") + Topics::camera_info[i];
    needed.push_back({Topics::camera_compressed[i], r.camera_frame[i]});
  }
  for (int i = 0; i < Topics::kLidars; ++i)
    if (r.lidar[i].size()) needed.push_back({Topics::lidar[i], r.lidar_frame[i]});
  for (int i = 0; i < Topics::kImus; ++i)
    for (const auto& f : imu_frames[i]) needed.push_back({Topics::imu[i], f});
  for (const auto& [what, frame] : needed)
    if (!r.frames.count(frame)) return "no /tf_static transform from '" + frame + "' (" + what + ") to base_link";
  return "";
}

}  // namespace

RecordingBuilder::RecordingBuilder(Recording* recording)
    : r_(recording), cloud_(std::make_unique<io::msg::PointCloud2>()) {
  resolve_calibration();
}
RecordingBuilder::~RecordingBuilder() = default;
RecordingBuilder::RecordingBuilder(RecordingBuilder&&) noexcept = default;
RecordingBuilder& RecordingBuilder::operator=(RecordingBuilder&&) noexcept = default;

RecordingBuilder::Added RecordingBuilder::add(const std::string& topic, uint64_t log_time, uint32_t sequence,
                                              const uint8_t* data, size_t size) {
  return add_at({topic, log_time, sequence, data, size, r_->path, "log time", log_time});
}

RecordingBuilder::Added RecordingBuilder::add(const io::MessageView& m) {
  return add_at({m.channel->topic, m.log_time, m.sequence, m.data, m.size, r_->path, "offset", m.end_offset});
}

RecordingBuilder::Added RecordingBuilder::add_at(const Incoming& m) {
  Added added;
  try {
    dispatch(m, &added);
  } catch (const Error& e) {
    r_->problems.push_back(m.where() + ": topic " + m.topic + ": message dropped: " + e.what());
    added = {};
  }
  // Also after a drop: an IMU frame is counted before its values are checked.
  if (calibration_changed_) resolve_calibration();
  return added;
}

// Filed at the stamp's place: one comparison and a push_back for the usual
// in-order arrival, a shift of the few later entries otherwise.
template <class T>
void RecordingBuilder::file(Series<T>& s, const std::string& topic, int64_t stamp, T value) {
  const auto [last, first] = last_arrival_.try_emplace(&s, stamp);
  if (!first) {
    if (stamp < last->second) r_->backwards.push_back({topic, last->second, stamp});
    last->second = stamp;
  }
  if (s.stamps.empty()) calibration_changed_ = true;  // a stream's first message may need calibration
  if (s.stamps.empty() || stamp >= s.stamps.back()) {
    s.stamps.push_back(stamp);
    s.values.push_back(std::move(value));
    return;
  }
  const auto at = std::upper_bound(s.stamps.begin(), s.stamps.end(), stamp) - s.stamps.begin();
  s.stamps.insert(s.stamps.begin() + at, stamp);
  s.values.insert(s.values.begin() + at, std::move(value));
}

void RecordingBuilder::on_camera(int i, const Incoming& m, Added* added) {
  const bool raw = m.topic == Topics::camera_raw[i];
  const char* type = raw ? "sensor_msgs/msg/Image" : "sensor_msgs/msg/CompressedImage";
  if (raw) {
    const auto image = io::decode<io::msg::Image>(m.data, m.size);
    if (image.encoding != "rgb8" || image.step < 3 * image.width || image.data.size() < size_t{image.step} * image.height)
      throw_bad_input(m.where() + ": Image: expected rgb8 with step >= 3*width and height*step bytes");
  } else {
    const auto image = io::decode<io::msg::CompressedImage>(m.data, m.size);
    int w = 0, h = 0;
    io::jpeg_dimensions(image.data.data(), image.data.size(), m.where(), &w, &h);  // header sanity only
  }
  const io::msg::Header h = read_header_prefix(m.data, m.size, type);
  if (r_->camera_frame[i].empty()) r_->camera_frame[i] = h.frame_id;
  *added = {true, true, MessageRef{m.log_time, m.sequence, raw}};
  file(r_->camera[i], m.topic, stamp_of(h), added->ref);
}

void RecordingBuilder::on_lidar(int i, const Incoming& m, Added* added) {
  io::decode_into(m.data, m.size, cloud_.get());
  io::PointCloudView view(*cloud_);
  for (const char* f : {"x", "y", "z", "intensity", "t"}) view.require_field(f);
  if (r_->lidar_frame[i].empty()) r_->lidar_frame[i] = cloud_->header.frame_id;
  *added = {true, true, MessageRef{m.log_time, m.sequence, false}};
  file(r_->lidar[i], m.topic, stamp_of(cloud_->header), added->ref);
}

void RecordingBuilder::on_imu(int i, const Incoming& m) {
  const auto imu = io::decode<io::msg::Imu>(m.data, m.size);
  if (imu_frames_[i].insert(imu.header.frame_id).second) calibration_changed_ = true;
  const auto& a = imu.linear_acceleration;
  const auto& g = imu.angular_velocity;
  require_finite({a.x, a.y, a.z, g.x, g.y, g.z}, "Imu");
  file(r_->imu[i], m.topic, stamp_of(imu.header), ImuValue{{a.x, a.y, a.z}, {g.x, g.y, g.z}});
}

bool RecordingBuilder::on_vehicle(const Incoming& m) {
  if (m.topic == Topics::odom) {
    const auto o = io::decode<io::msg::Odometry>(m.data, m.size);
    const auto& p = o.pose.pose;
    const auto& q = p.orientation;
    require_finite({p.position.x, p.position.y, p.position.z, q.w, q.x, q.y, q.z, o.twist.twist.linear.x,
                    o.twist.twist.angular.z}, "Odometry");
    if (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z < 1e-12) throw_bad_input("Odometry: zero orientation quaternion");
    OdomValue v{{normalized({q.w, q.x, q.y, q.z}), {p.position.x, p.position.y, p.position.z}},
                o.twist.twist.linear.x,
                o.twist.twist.angular.z};
    file(r_->odom, m.topic, stamp_of(o.header), v);
    return true;
  }
  if (m.topic == Topics::joints) {
    const auto j = io::decode<io::msg::JointState>(m.data, m.size);
    JointValue v;
    for (size_t k = 0; k < j.name.size() && k < j.position.size(); ++k) {
      if (j.name[k] == "articulation") v.articulation = j.position[k];
      if (j.name[k] == "boom") v.boom = j.position[k];
      if (j.name[k] == "bucket") v.bucket = j.position[k];
    }
    file(r_->joints, m.topic, stamp_of(j.header), v);
    return true;
  }
  if (m.topic == Topics::command) {
    const auto c = io::decode<io::msg::LoaderCommand>(m.data, m.size);
    require_finite({c.vx, c.articulation, c.boom_rate, c.bucket_rate}, "LoaderCommand");
    file(r_->command, m.topic, stamp_of(c.header), CommandValue{c.vx, c.articulation, c.boom_rate, c.bucket_rate});
    return true;
  }
  return false;
}

void RecordingBuilder::dispatch(const Incoming& m, Added* added) {
  for (int i = 0; i < Topics::kCameras; ++i) {
    if (m.topic == Topics::camera_compressed[i] || m.topic == Topics::camera_raw[i]) return on_camera(i, m, added);
    if (m.topic == Topics::camera_info[i]) {
      io::decode<io::msg::CameraInfo>(m.data, m.size);
      if (!r_->camera_info[i]) calibration_changed_ = true;
      r_->camera_info[i] = true;
      added->kept = true;
      return;
    }
  }
  for (int i = 0; i < Topics::kLidars; ++i)
    if (m.topic == Topics::lidar[i]) return on_lidar(i, m, added);
  for (int i = 0; i < Topics::kImus; ++i)
    if (m.topic == Topics::imu[i]) {
      on_imu(i, m);
      added->kept = true;
      return;
    }
  if (on_vehicle(m)) {
    added->kept = true;
  } else if (m.topic == Topics::prompt) {
    auto s = io::decode<io::msg::String>(m.data, m.size);
    file(r_->prompt, m.topic, static_cast<int64_t>(m.log_time), std::move(s.data));
    added->kept = true;
  } else if (m.topic == Topics::tf_static) {
    for (const auto& t : io::decode<io::msg::TFMessage>(m.data, m.size).transforms)
      tf_[t.child_frame_id] = {t.header.frame_id, pose_of(t.transform)};
    calibration_changed_ = true;
    added->kept = true;
  }
}

void RecordingBuilder::resolve_calibration() {
  resolve_frames(*r_, tf_);
  r_->calibration_problem = calibration_problem(*r_, imu_frames_);
  calibration_changed_ = false;
}

}  // namespace sensvla::data
