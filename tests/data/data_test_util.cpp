// Fixture writer of data_test_util.h.
#include "data_test_util.h"

#include <algorithm>

namespace sensvla::testing {

namespace {

io::msg::Quaternion yaw_quat(double yaw) {
  io::msg::Quaternion q;
  q.w = std::cos(yaw / 2);
  q.z = std::sin(yaw / 2);
  return q;
}

class Writer {
 public:
  Writer(const std::string& path, const Fixture& f) : f_(f), w_(path, f.writer) {}

  template <class T>
  void series(const std::string& topic, double hz, int64_t offset, const std::function<T(int64_t)>& make) {
    const uint16_t ch = io::add_ros2_channel<T>(w_, topic);
    const int64_t period = static_cast<int64_t>(1e9 / hz + 0.5);
    const int n = static_cast<int>(f_.duration_s * hz + 0.5);
    for (int i = 0; i < n; ++i) {
      const int64_t nominal = kBaseNs + offset + int64_t{i} * period;
      if (f_.keep && !f_.keep(topic, i, nominal)) continue;
      const int64_t stamp = f_.restamp ? f_.restamp(topic, i, nominal) : nominal;
      T m = make(stamp);
      set_stamp(m, stamp);
      pending_.push_back({nominal, ch, io::encode(m)});
    }
  }
  // Messages at explicit stamps (no keep/restamp hooks).
  template <class T>
  void series_at(const std::string& topic, const std::vector<int64_t>& stamps, const std::function<T(int64_t)>& make) {
    const uint16_t ch = io::add_ros2_channel<T>(w_, topic);
    for (int64_t stamp : stamps) {
      T m = make(stamp);
      set_stamp(m, stamp);
      pending_.push_back({stamp, ch, io::encode(m)});
    }
  }
  // Messages are written in order of their nominal stamp, which is also
  // their log time (a recorder logs on receipt): a re-stamped message keeps
  // its place in the file and only its header stamp changes.
  void flush_sorted_by_nominal() {
    std::stable_sort(pending_.begin(), pending_.end(),
                     [](const Pending& a, const Pending& b) { return a.stamp < b.stamp; });
    for (const auto& p : pending_) w_.write_message(p.channel, static_cast<uint64_t>(p.stamp), static_cast<uint64_t>(p.stamp), p.bytes.data(), p.bytes.size());
    pending_.clear();
  }
  io::McapWriter& raw() { return w_; }

 private:
  template <class T>
  static void set_stamp(T& m, int64_t stamp) {
    if constexpr (std::is_same_v<T, io::msg::String> || std::is_same_v<T, io::msg::TFMessage>) {
      (void)m;
      (void)stamp;
    } else {
      m.header.stamp = io::time_from_ns(static_cast<uint64_t>(stamp));
    }
  }
  struct Pending {
    int64_t stamp;
    uint16_t channel;
    std::vector<uint8_t> bytes;
  };
  const Fixture& f_;
  io::McapWriter w_;
  std::vector<Pending> pending_;
};

io::msg::TFMessage tf_static(const Fixture& f) {
  io::msg::TFMessage tf;
  auto add = [&](const std::string& child, double x, double yaw) {
    io::msg::TransformStamped t;
    t.header.frame_id = "base_link";
    t.child_frame_id = child;
    t.transform.translation.x = x;
    t.transform.translation.z = 1.5;
    t.transform.rotation = yaw_quat(yaw);
    tf.transforms.push_back(t);
  };
  double x, yaw;
  lidar_extrinsics(f, 0, &x, &yaw);
  add("lidar_front", x, yaw);
  lidar_extrinsics(f, 1, &x, &yaw);
  if (f.tf_lidar_rear) add("lidar_rear", x, yaw);
  add("camera_front", 2.2, 0);
  add("camera_rear", -2.2, 3.14159265358979);
  add("imu_front", 2.5, 0);
  add("imu_rear", -1.0, 0);
  add("imu_cab", 0.0, 0);
  return tf;
}

}  // namespace

io::msg::PointCloud2 wall_sweep(const Fixture& f, int lidar, int64_t stamp, const std::string& frame) {
  const int n = f.points_per_sweep;
  auto cloud = io::make_point_cloud({{"x"}, {"y"}, {"z"}, {"intensity"}, {"t"}, {"ring", io::msg::PointField::UINT16}}, n);
  cloud.header.frame_id = frame;
  double sx, syaw;
  lidar_extrinsics(f, lidar, &sx, &syaw);
  for (int j = 0; j < n; ++j) {
    const double t = 0.09 * j / n;
    const CirclePose p = circle_pose(f, stamp + static_cast<int64_t>(static_cast<float>(t) * 1e9 + 0.5));
    double wx, wy, wz;
    wall_point(j, n, &wx, &wy, &wz);
    // world -> base_link -> sensor (planar rotations; sensor 1.5 m up)
    const double bx = std::cos(p.yaw) * (wx - p.x) + std::sin(p.yaw) * (wy - p.y);
    const double by = -std::sin(p.yaw) * (wx - p.x) + std::cos(p.yaw) * (wy - p.y);
    const double lx = std::cos(syaw) * (bx - sx) + std::sin(syaw) * by;
    const double ly = -std::sin(syaw) * (bx - sx) + std::cos(syaw) * by;
    io::set_point_field(cloud, j, 0, lx);
    io::set_point_field(cloud, j, 1, ly);
    io::set_point_field(cloud, j, 2, wz - 1.5);
    io::set_point_field(cloud, j, 3, j);
    io::set_point_field(cloud, j, 4, static_cast<float>(t));
    io::set_point_field(cloud, j, 5, j % 16);
  }
  return cloud;
}

namespace {

void write_vehicle(Writer& w, const Fixture& f) {
  w.series<io::msg::LoaderCommand>("/vehicle/command", 25, 0, [&](int64_t t) {
    io::msg::LoaderCommand c;
    c.vx = f.speed;
    c.articulation = 0.1 + 1e-3 * static_cast<double>((t - kBaseNs) / (40 * kMs));  // tick number, traceable
    c.boom_rate = 0.05;
    c.bucket_rate = -0.02;
    return c;
  });
  w.series<io::msg::Odometry>("/vehicle/odom", 25, 0, [&](int64_t t) {
    const CirclePose p = circle_pose(f, t);
    io::msg::Odometry o;
    o.header.frame_id = "odom";
    o.child_frame_id = "base_link";
    o.pose.pose.position.x = p.x;
    o.pose.pose.position.y = p.y;
    o.pose.pose.orientation = yaw_quat(p.yaw);
    o.twist.twist.linear.x = f.speed;
    o.twist.twist.angular.z = f.yaw_rate;
    return o;
  });
  w.series<io::msg::JointState>("/vehicle/joints", 25, 0, [&](int64_t) {
    io::msg::JointState j;
    j.name = {"articulation", "boom", "bucket"};
    j.position = {0.1, 0.2, 0.3};
    return j;
  });
}

// IMU i: ax = 0.1 i, wz = yaw_rate + 1e-6 * (ms since start), so a value names its time.
void write_imus(Writer& w, const Fixture& f) {
  const char* imus[3] = {"/sensors/imu_front", "/sensors/imu_rear", "/sensors/imu_cab"};
  const char* imu_frames[3] = {"imu_front", "imu_rear", "imu_cab"};
  for (int i = 0; i < 3; ++i) {
    w.series<io::msg::Imu>(imus[i], 100, 0, [&, i](int64_t t) {
      io::msg::Imu m;
      m.header.frame_id = imu_frames[i];
      m.linear_acceleration = {0.1 * i, f.speed * f.yaw_rate, 9.81};
      if (i == 0 && (t - kBaseNs) / (10 * kMs) == f.imu_front_nan_index) m.linear_acceleration.x = std::nan("");
      m.angular_velocity = {0, 0, f.yaw_rate + 1e-6 * static_cast<double>((t - kBaseNs) / kMs)};
      return m;
    });
  }
}

// 16 x 12 frames with pixel k = 7k mod 256; front optionally raw rgb8.
void write_cameras(Writer& w, const Fixture& f) {
  std::vector<uint8_t> rgb(16 * 12 * 3);
  for (size_t k = 0; k < rgb.size(); ++k) rgb[k] = static_cast<uint8_t>(k * 7);
  const auto jpeg = io::encode_jpeg(rgb.data(), 16, 12, 90);
  const char* cams[2] = {"camera_front", "camera_rear"};
  for (int i = 0; i < 2; ++i) {
    const std::string base = std::string("/sensors/") + cams[i];
    auto compressed = [&, i](int64_t) { return io::msg::CompressedImage{{{}, cams[i]}, "jpeg", jpeg}; };
    if (i == 0 && f.raw_front_camera) {
      w.series<io::msg::Image>(base + "/image", 15, 10 * kMs,
                               [&](int64_t) { return io::msg::Image{{{}, "camera_front"}, 12, 16, "rgb8", 0, 48, rgb}; });
    } else if (i == 0 && !f.camera_front_stamps.empty()) {
      w.series_at<io::msg::CompressedImage>(base + "/image/compressed", f.camera_front_stamps, compressed);
    } else {
      w.series<io::msg::CompressedImage>(base + "/image/compressed", 15, 10 * kMs, compressed);
    }
    if (i == 0 && !f.camera_info_front) continue;
    w.series<io::msg::CameraInfo>(base + "/camera_info", 1, 0, [&, i](int64_t) {
      io::msg::CameraInfo c;
      c.header.frame_id = cams[i];
      c.width = 16;
      c.height = 12;
      return c;
    });
  }
}

}  // namespace

std::string write_fixture(const std::string& path, const Fixture& f) {
  Writer w(path, f);
  w.raw().write_metadata({"sensvla", {{"scenario", f.scenario}, {"seed", "7"}, {"simulator", "fixture"}}});
  w.series<io::msg::TFMessage>("/tf_static", 1.0 / f.duration_s, 0, [&](int64_t) { return tf_static(f); });
  w.series<io::msg::String>("/task/prompt", 1.0 / f.duration_s, 0,
                            [&](int64_t) { return io::msg::String{"load the truck"}; });
  write_vehicle(w, f);
  write_imus(w, f);
  write_cameras(w, f);
  const char* lidars[2] = {"lidar_front", "lidar_rear"};
  for (int i = 0; i < 2; ++i) {
    w.series<io::msg::PointCloud2>(std::string("/sensors/") + lidars[i] + "/points", 10, 5 * kMs + i * 20 * kMs,
                                   [&, i](int64_t t) { return wall_sweep(f, i, t, lidars[i]); });
  }
  w.flush_sorted_by_nominal();
  w.raw().close();
  return path;
}

}  // namespace sensvla::testing
