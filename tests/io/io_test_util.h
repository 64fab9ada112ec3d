// Shared fixtures of the io tests: random messages of every SPEC §2 type
// (deterministic from a seed) and a small multi-topic recording writer.
#pragma once

#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/mcap_writer.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"

namespace sensvla::io::testing {

class RandomMessages {
 public:
  explicit RandomMessages(uint32_t seed) : rng_(seed) {}

  double real() { return std::uniform_real_distribution<double>(-100, 100)(rng_); }
  uint32_t u32(uint32_t max) { return std::uniform_int_distribution<uint32_t>(0, max)(rng_); }
  // Lengths 0..max, so strings land on every alignment.
  std::string text(size_t max = 9) {
    std::string s(u32(static_cast<uint32_t>(max)), 'a');
    for (auto& c : s) c = static_cast<char>('a' + u32(25));
    return s;
  }
  std::vector<uint8_t> bytes(size_t max) {
    std::vector<uint8_t> v(u32(static_cast<uint32_t>(max)));
    for (auto& b : v) b = static_cast<uint8_t>(u32(255));
    return v;
  }
  std::vector<double> reals(size_t max) {
    std::vector<double> v(u32(static_cast<uint32_t>(max)));
    for (auto& x : v) x = real();
    return v;
  }
  template <size_t N>
  std::array<double, N> fixed() {
    std::array<double, N> a;
    for (auto& x : a) x = real();
    return a;
  }
  msg::Header header() { return {{static_cast<int32_t>(u32(2000000000)), u32(999999999)}, text()}; }
  msg::Vector3 vec() { return {real(), real(), real()}; }
  msg::Quaternion quat() { return {real(), real(), real(), real()}; }

  msg::String string() { return {text(40)}; }
  msg::LoaderCommand command() { return {header(), real(), real(), real(), real()}; }
  msg::Imu imu() {
    return {header(), quat(), fixed<9>(), vec(), fixed<9>(), vec(), fixed<9>()};
  }
  msg::JointState joints() {
    msg::JointState j;
    j.header = header();
    for (uint32_t i = 0, n = u32(4); i < n; ++i) j.name.push_back(text());
    j.position = reals(4);
    j.velocity = reals(4);
    j.effort = reals(4);
    return j;
  }
  msg::Odometry odom() {
    msg::Odometry o;
    o.header = header();
    o.child_frame_id = text();
    o.pose.pose = {{real(), real(), real()}, quat()};
    o.pose.covariance = fixed<36>();
    o.twist.twist = {vec(), vec()};
    o.twist.covariance = fixed<36>();
    return o;
  }
  msg::TransformStamped transform() { return {header(), text(), {vec(), quat()}}; }
  msg::TFMessage tf() {
    msg::TFMessage m;
    for (uint32_t i = 0, n = u32(4); i < n; ++i) m.transforms.push_back(transform());
    return m;
  }
  msg::CompressedImage compressed_image() { return {header(), u32(1) ? "jpeg" : "png", bytes(64)}; }
  msg::Image image() {
    msg::Image m;
    m.header = header();
    m.height = 1 + u32(4);
    m.width = 1 + u32(4);
    m.encoding = "rgb8";
    m.is_bigendian = static_cast<uint8_t>(u32(1));
    m.step = m.width * 3;
    m.data = std::vector<uint8_t>(static_cast<size_t>(m.step) * m.height, static_cast<uint8_t>(u32(255)));
    return m;
  }
  msg::CameraInfo camera_info() {
    msg::CameraInfo m;
    m.header = header();
    m.height = 480 + u32(10);
    m.width = 640 + u32(10);
    m.distortion_model = "plumb_bob";
    m.d = reals(5);
    m.k = fixed<9>();
    m.r = fixed<9>();
    m.p = fixed<12>();
    m.binning_x = u32(2);
    m.binning_y = u32(2);
    m.roi = {u32(9), u32(9), u32(99), u32(99), u32(1) == 1};
    return m;
  }
  // SPEC §2 lidar layout: x, y, z, intensity, t (float32), ring (uint16).
  msg::PointCloud2 cloud(uint32_t points = 0) {
    msg::PointCloud2 c = make_point_cloud({{"x"}, {"y"}, {"z"}, {"intensity"}, {"t"}, {"ring", msg::PointField::UINT16}},
                                          points ? points : u32(20), 1, u32(1) == 1);
    c.header = header();
    for (size_t i = 0; i < c.width; ++i) {
      for (int f = 0; f < 5; ++f) set_point_field(c, i, f, static_cast<float>(real()));
      set_point_field(c, i, 5, u32(127));
    }
    c.is_dense = u32(1) == 1;
    return c;
  }

 private:
  std::mt19937 rng_;
};

// One message of every type, encoded, with its topic, type and JSON view.
struct Sample {
  std::string topic, type;
  std::vector<uint8_t> cdr;
  nlohmann::json json;
};

template <class T>
Sample make_sample(const std::string& topic, const T& m, bool big_endian = false) {
  return {topic, ros_type_name<T>(), encode(m, big_endian), to_json(m)};
}

inline std::vector<Sample> one_of_each(uint32_t seed, bool big_endian = false) {
  RandomMessages r(seed);
  return {make_sample("/task/prompt", r.string(), big_endian),
          make_sample("/vehicle/command", r.command(), big_endian),
          make_sample("/sensors/imu_front", r.imu(), big_endian),
          make_sample("/vehicle/joints", r.joints(), big_endian),
          make_sample("/vehicle/odom", r.odom(), big_endian),
          make_sample("/tf_static", r.tf(), big_endian),
          make_sample("/debug/transform", r.transform(), big_endian),
          make_sample("/sensors/camera_front/image/compressed", r.compressed_image(), big_endian),
          make_sample("/ground_truth/bev", r.image(), big_endian),
          make_sample("/sensors/camera_front/camera_info", r.camera_info(), big_endian),
          make_sample("/sensors/lidar_front/points", r.cloud(), big_endian),
          make_sample("/debug/header", r.header(), big_endian),
          make_sample("/debug/time", msg::Time{static_cast<int32_t>(r.u32(100)), r.u32(1000)}, big_endian)};
}

// Writes `rounds` rounds of one_of_each() (one round every 10 ms, messages
// 1 us apart within a round) and returns how many messages it wrote.
inline size_t write_recording(McapWriter& w, int rounds, uint32_t seed = 1) {
  std::map<std::string, uint16_t> channels;
  size_t n = 0;
  for (int round = 0; round < rounds; ++round) {
    auto samples = one_of_each(seed + round, round % 3 == 2);
    for (size_t i = 0; i < samples.size(); ++i) {
      const auto& s = samples[i];
      if (!channels.count(s.topic)) channels[s.topic] = add_ros2_channel(w, s.topic, s.type);
      uint64_t t = 1'000'000'000ull + round * 10'000'000ull + i * 1000;
      w.write_message(channels[s.topic], t, t + 7, s.cdr.data(), s.cdr.size());
      ++n;
    }
  }
  return n;
}

}  // namespace sensvla::io::testing
