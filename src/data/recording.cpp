// Loading a recording for time sync (see recording.h).
#include "data/recording.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <filesystem>
#include <numeric>
#include <set>

#include "core/error.h"
#include "io/cdr.h"
#include "io/image_codec.h"
#include "io/mcap_reader.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"

namespace sensvla::data {

const std::array<const char*, Topics::kCameras> Topics::camera_compressed = {
    "/sensors/camera_front/image/compressed", "/sensors/camera_rear/image/compressed"};
const std::array<const char*, Topics::kCameras> Topics::camera_raw = {"/sensors/camera_front/image",
                                                                       "/sensors/camera_rear/image"};
const std::array<const char*, Topics::kCameras> Topics::camera_info = {"/sensors/camera_front/camera_info",
                                                                        "/sensors/camera_rear/camera_info"};
const std::array<const char*, Topics::kLidars> Topics::lidar = {"/sensors/lidar_front/points",
                                                                 "/sensors/lidar_rear/points"};
const std::array<const char*, Topics::kImus> Topics::imu = {"/sensors/imu_front", "/sensors/imu_rear",
                                                             "/sensors/imu_cab"};
const char* const Topics::odom = "/vehicle/odom";
const char* const Topics::joints = "/vehicle/joints";
const char* const Topics::command = "/vehicle/command";
const char* const Topics::tf_static = "/tf_static";
const char* const Topics::prompt = "/task/prompt";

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

// Everything load_recording collects while the messages stream past.
class Collector {
 public:
  explicit Collector(Recording* r) : r_(r) {}

  void on_message(const io::MessageView& m) {
    const std::string& topic = m.channel->topic;
    try {
      dispatch(topic, m);
    } catch (const Error& e) {
      r_->problems.push_back(r_->path + ": offset " + std::to_string(m.end_offset) + ": topic " + topic +
                             ": message dropped: " + e.what());
    }
  }
  std::map<std::string, std::pair<std::string, Pose>> tf;  // child -> (parent, transform)
  std::array<std::set<std::string>, Topics::kImus> imu_frames;

 private:
  template <class T>
  void push(Series<T>& s, const std::string& topic, int64_t stamp, T value) {
    if (!s.stamps.empty() && stamp < s.stamps.back()) r_->backwards.push_back({topic, s.stamps.back(), stamp});
    s.stamps.push_back(stamp);
    s.values.push_back(std::move(value));
  }
  void dispatch(const std::string& topic, const io::MessageView& m);
  void on_camera(int i, const io::MessageView& m);
  void on_lidar(int i, const io::MessageView& m);
  bool on_vehicle(const std::string& topic, const io::MessageView& m);  // odom, joints, command

  Recording* r_;
  io::msg::PointCloud2 cloud_;  // reused: validating a sweep allocates once
};

void Collector::on_camera(int i, const io::MessageView& m) {
  const bool raw = m.channel->topic == Topics::camera_raw[i];
  const char* type = raw ? "sensor_msgs/msg/Image" : "sensor_msgs/msg/CompressedImage";
  const std::string where = r_->path + ": offset " + std::to_string(m.end_offset);
  if (raw) {
    const auto image = io::decode<io::msg::Image>(m.data, m.size);
    if (image.encoding != "rgb8" || image.step < 3 * image.width || image.data.size() < size_t{image.step} * image.height)
      throw_bad_input(where + ": Image: expected rgb8 with step >= 3*width and height*step bytes");
  } else {
    const auto image = io::decode<io::msg::CompressedImage>(m.data, m.size);
    int w = 0, h = 0;
    io::jpeg_dimensions(image.data.data(), image.data.size(), where, &w, &h);  // header sanity only
  }
  const io::msg::Header h = read_header_prefix(m.data, m.size, type);
  if (r_->camera_frame[i].empty()) r_->camera_frame[i] = h.frame_id;
  push(r_->camera[i], m.channel->topic, stamp_of(h), MessageRef{m.log_time, m.sequence, raw});
}

void Collector::on_lidar(int i, const io::MessageView& m) {
  io::decode_into(m.data, m.size, &cloud_);
  io::PointCloudView view(cloud_);
  for (const char* f : {"x", "y", "z", "intensity", "t"}) view.require_field(f);
  if (r_->lidar_frame[i].empty()) r_->lidar_frame[i] = cloud_.header.frame_id;
  push(r_->lidar[i], m.channel->topic, stamp_of(cloud_.header), MessageRef{m.log_time, m.sequence, false});
}

bool Collector::on_vehicle(const std::string& topic, const io::MessageView& m) {
  if (topic == Topics::odom) {
    const auto o = io::decode<io::msg::Odometry>(m.data, m.size);
    const auto& p = o.pose.pose;
    const auto& q = p.orientation;
    require_finite({p.position.x, p.position.y, p.position.z, q.w, q.x, q.y, q.z, o.twist.twist.linear.x,
                    o.twist.twist.angular.z}, "Odometry");
    if (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z < 1e-12) throw_bad_input("Odometry: zero orientation quaternion");
    OdomValue v{{normalized({p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z}),
                 {p.position.x, p.position.y, p.position.z}},
                o.twist.twist.linear.x,
                o.twist.twist.angular.z};
    push(r_->odom, topic, stamp_of(o.header), v);
    return true;
  }
  if (topic == Topics::joints) {
    const auto j = io::decode<io::msg::JointState>(m.data, m.size);
    JointValue v;
    for (size_t k = 0; k < j.name.size() && k < j.position.size(); ++k) {
      if (j.name[k] == "articulation") v.articulation = j.position[k];
      if (j.name[k] == "boom") v.boom = j.position[k];
      if (j.name[k] == "bucket") v.bucket = j.position[k];
    }
    push(r_->joints, topic, stamp_of(j.header), v);
    return true;
  }
  if (topic == Topics::command) {
    const auto c = io::decode<io::msg::LoaderCommand>(m.data, m.size);
    require_finite({c.vx, c.articulation, c.boom_rate, c.bucket_rate}, "LoaderCommand");
    push(r_->command, topic, stamp_of(c.header), CommandValue{c.vx, c.articulation, c.boom_rate, c.bucket_rate});
    return true;
  }
  return false;
}

void Collector::dispatch(const std::string& topic, const io::MessageView& m) {
  for (int i = 0; i < Topics::kCameras; ++i) {
    if (topic == Topics::camera_compressed[i] || topic == Topics::camera_raw[i]) return on_camera(i, m);
    if (topic == Topics::camera_info[i]) {
      io::decode<io::msg::CameraInfo>(m.data, m.size);
      r_->camera_info[i] = true;
      return;
    }
  }
  for (int i = 0; i < Topics::kLidars; ++i)
    if (topic == Topics::lidar[i]) return on_lidar(i, m);
  for (int i = 0; i < Topics::kImus; ++i) {
    if (topic != Topics::imu[i]) continue;
    const auto imu = io::decode<io::msg::Imu>(m.data, m.size);
    imu_frames[i].insert(imu.header.frame_id);
    const auto& a = imu.linear_acceleration;
    const auto& g = imu.angular_velocity;
    require_finite({a.x, a.y, a.z, g.x, g.y, g.z}, "Imu");
    return push(r_->imu[i], topic, stamp_of(imu.header), ImuValue{{a.x, a.y, a.z}, {g.x, g.y, g.z}});
  }
  if (on_vehicle(topic, m)) return;
  if (topic == Topics::prompt) {
    auto s = io::decode<io::msg::String>(m.data, m.size);
    return push(r_->prompt, topic, static_cast<int64_t>(m.log_time), std::move(s.data));
  }
  if (topic == Topics::tf_static) {
    for (const auto& t : io::decode<io::msg::TFMessage>(m.data, m.size).transforms)
      tf[t.child_frame_id] = {t.header.frame_id, pose_of(t.transform)};
  }
}

template <class T>
void sort_by_stamp(Series<T>& s) {
  std::vector<size_t> order(s.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return s.stamps[a] < s.stamps[b]; });
  Series<T> sorted;
  for (size_t i : order) {
    sorted.stamps.push_back(s.stamps[i]);
    sorted.values.push_back(std::move(s.values[i]));
  }
  s = std::move(sorted);
}

// Chains /tf_static edges up to base_link; a cycle or a dangling parent
// leaves the frame unresolved.
void resolve_frames(Recording& r, const std::map<std::string, std::pair<std::string, Pose>>& tf) {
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

std::string calibration_problem(const Recording& r, const Collector& c) {
  std::vector<std::pair<std::string, std::string>> needed;  // (what, frame)
  for (int i = 0; i < Topics::kCameras; ++i) {
    if (!r.camera[i].size()) continue;  // a missing camera is the camera rule's, not calibration's
    if (!r.camera_info[i]) return std::string("no CameraInfo on ") + Topics::camera_info[i];
    needed.push_back({Topics::camera_compressed[i], r.camera_frame[i]});
  }
  for (int i = 0; i < Topics::kLidars; ++i)
    if (r.lidar[i].size()) needed.push_back({Topics::lidar[i], r.lidar_frame[i]});
  for (int i = 0; i < Topics::kImus; ++i)
    for (const auto& f : c.imu_frames[i]) needed.push_back({Topics::imu[i], f});
  for (const auto& [what, frame] : needed)
    if (!r.frames.count(frame)) return "no /tf_static transform from '" + frame + "' (" + what + ") to base_link";
  return "";
}

}  // namespace

Recording load_recording(const std::string& path) {
  Recording r;
  r.path = path;
  r.name = std::filesystem::path(path).stem().string();
  io::ReaderOptions reader_options;
  auto reader = io::McapReader::open(path, reader_options);
  for (const auto& p : reader->problems())
    r.problems.push_back(path + ": offset " + std::to_string(p.offset) + ": " + p.message);
  for (const auto& m : reader->metadata())
    if (m.name == "sensvla") r.metadata = {m.metadata.begin(), m.metadata.end()};
  if (r.metadata.count("scenario")) r.task_group = r.metadata["scenario"];

  Collector collector(&r);
  io::ReadOptions read;
  read.order = io::ReadOptions::Order::File;  // the recorder's order: backwards stamps stay visible
  const size_t known_problems = reader->problems().size();
  reader->read_messages(read, [&](const io::MessageView& m) { collector.on_message(m); });
  for (size_t i = known_problems; i < reader->problems().size(); ++i)
    r.problems.push_back(path + ": offset " + std::to_string(reader->problems()[i].offset) + ": " +
                         reader->problems()[i].message);

  sort_by_stamp(r.command);
  sort_by_stamp(r.odom);
  sort_by_stamp(r.joints);
  sort_by_stamp(r.prompt);
  for (auto& s : r.imu) sort_by_stamp(s);
  for (auto& s : r.camera) sort_by_stamp(s);
  for (auto& s : r.lidar) sort_by_stamp(s);
  resolve_frames(r, collector.tf);
  r.calibration_problem = calibration_problem(r, collector);
  return r;
}

const Pose& frame_pose(const Recording& r, const std::string& frame) {
  auto it = r.frames.find(frame);
  if (it == r.frames.end()) throw_bad_input(r.path + ": no /tf_static extrinsics for frame '" + frame + "'");
  return it->second;
}

}  // namespace sensvla::data
