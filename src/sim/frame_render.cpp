// Frame rendering for `inspect --frame` (see frame_render.h).
#include "sim/frame_render.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "core/error.h"
#include "io/image_codec.h"
#include "io/mcap_reader.h"
#include "io/pointcloud.h"
#include "io/ros_messages.h"
#include "sim/geometry.h"

namespace sensvla::sim {
namespace {

constexpr double kX0 = -30.4, kX1 = 40.0, kY0 = -25.6, kY1 = 25.6, kPx = 0.1;  // BEV extent (LidarConfig), m/px
constexpr int kCameraPanel = 352;                                                // width of each camera panel

Pose to_pose(const io::msg::Point& t, const io::msg::Quaternion& q) {
  return {from_quat({q.x, q.y, q.z, q.w}), {t.x, t.y, t.z}};
}

struct Inputs {
  std::map<std::string, Pose> tf;                 // base_link <- frame
  std::vector<std::pair<uint64_t, Pose>> odom;    // odom <- base_link, by stamp
  io::msg::CompressedImage camera[2];
  std::vector<io::msg::PointCloud2> sweeps;
};

Inputs read_inputs(io::McapReader& reader, uint64_t t_ns) {
  Inputs in;
  io::ReadOptions opt;
  opt.start_time = t_ns > 2000000000ull ? t_ns - 2000000000ull : 0;
  opt.end_time = t_ns + 1000000000ull;  // log times trail stamps by the transport latency
  reader.read_messages(io::ReadOptions{0, UINT64_MAX, {"/tf_static"}}, [&](const io::MessageView& m) {
    for (const auto& t : io::decode<io::msg::TFMessage>(m.data, m.size).transforms) {
      const auto& tr = t.transform.translation;
      in.tf[t.child_frame_id] = to_pose({tr.x, tr.y, tr.z}, t.transform.rotation);
    }
  });
  reader.read_messages(opt, [&](const io::MessageView& m) {
    const std::string& topic = m.channel->topic;
    if (topic == "/vehicle/odom") {
      auto o = io::decode<io::msg::Odometry>(m.data, m.size);
      in.odom.emplace_back(io::time_to_ns(o.header.stamp), to_pose(o.pose.pose.position, o.pose.pose.orientation));
    } else if (topic == "/sensors/camera_front/image/compressed" || topic == "/sensors/camera_rear/image/compressed") {
      auto img = io::decode<io::msg::CompressedImage>(m.data, m.size);
      const uint64_t s = io::time_to_ns(img.header.stamp);
      auto& slot = in.camera[topic.find("rear") != std::string::npos];
      if (s <= t_ns && s >= io::time_to_ns(slot.header.stamp)) slot = std::move(img);
    } else if (topic == "/sensors/lidar_front/points" || topic == "/sensors/lidar_rear/points") {
      auto cloud = io::decode<io::msg::PointCloud2>(m.data, m.size);
      const uint64_t s = io::time_to_ns(cloud.header.stamp);
      if (s <= t_ns && s + 500000000ull > t_ns) in.sweeps.push_back(std::move(cloud));
    }
  });
  std::sort(in.odom.begin(), in.odom.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return in;
}

// Odometry pose at `ns`, linearly interpolated (clamped at the ends).
bool odom_at(const Inputs& in, uint64_t ns, Pose* out) {
  if (in.odom.empty()) return false;
  auto it = std::lower_bound(in.odom.begin(), in.odom.end(), ns, [](const auto& a, uint64_t v) { return a.first < v; });
  if (it == in.odom.begin()) return *out = it->second, true;
  if (it == in.odom.end()) return *out = in.odom.back().second, true;
  const auto& a = *(it - 1);
  const double s = static_cast<double>(ns - a.first) / static_cast<double>(it->first - a.first);
  *out = lerp(a.second, it->second, s);
  return true;
}

void height_colour(double z, double intensity, uint8_t* px) {
  const double h = clamp((z + 4.0) / 7.0, 0.0, 1.0), b = 0.55 + 0.45 * clamp(intensity / 160.0, 0.0, 1.0);
  // Blue (low) -> green -> yellow -> red (high).
  const double r = clamp(2 * h - 0.5, 0.0, 1.0), g = clamp(h < 0.5 ? 2 * h : 2 - 2 * h + 0.4, 0.0, 1.0);
  const double bl = clamp(1 - 2 * h, 0.0, 1.0);
  px[0] = static_cast<uint8_t>(255 * r * b), px[1] = static_cast<uint8_t>(255 * g * b), px[2] = static_cast<uint8_t>(255 * bl * b);
}

// Paints the fused cloud into the BEV panel at (ox, oy) of the canvas.
void paint_bev(const Inputs& in, uint64_t t_ns, FrameRender* out, int ox, int oy) {
  const int bw = static_cast<int>(std::lround((kY1 - kY0) / kPx)), bh = static_cast<int>(std::lround((kX1 - kX0) / kPx));
  auto put = [&](double x, double y, const uint8_t* c) {
    const int col = static_cast<int>((kY1 - y) / kPx), row = static_cast<int>((kX1 - x) / kPx);
    if (col < 0 || row < 0 || col >= bw || row >= bh) return;
    std::copy(c, c + 3, &out->rgb[((static_cast<size_t>(oy + row)) * out->width + ox + col) * 3]);
  };
  const uint8_t grid[3] = {55, 55, 60}, machine[3] = {255, 255, 255};
  for (double x = std::ceil(kX0 / 10) * 10; x <= kX1; x += 10)
    for (double y = kY0; y < kY1; y += kPx / 2) put(x, y, grid);
  for (double y = std::ceil(kY0 / 10) * 10; y <= kY1; y += 10)
    for (double x = kX0; x < kX1; x += kPx / 2) put(x, y, grid);
  auto lf = in.tf.find("lidar_front");
  Pose odom_t;
  if (lf == in.tf.end() || !odom_at(in, t_ns, &odom_t)) {
    out->notes.push_back(lf == in.tf.end() ? "no lidar_front in /tf_static: no BEV" : "no odometry near T: no BEV");
    return;
  }
  const Pose front_from_base = lf->second.inverse();
  for (const auto& cloud : in.sweeps) {
    auto tf = in.tf.find(cloud.header.frame_id);
    if (tf == in.tf.end()) {
      out->notes.push_back("no " + cloud.header.frame_id + " in /tf_static: sweep skipped");
      continue;
    }
    io::PointCloudView v(cloud);
    const int fx = v.require_field("x"), fy = v.require_field("y"), fz = v.require_field("z");
    const int fi = v.field_index("intensity"), ft = v.field_index("t");
    const uint64_t stamp = io::time_to_ns(cloud.header.stamp);
    for (size_t i = 0; i < v.size(); ++i) {
      Pose odom_p;
      const uint64_t pt = stamp + static_cast<uint64_t>(ft >= 0 ? std::max(0.0, v.get(i, ft)) * 1e9 : 0);
      odom_at(in, pt, &odom_p);
      const Vec3 p = (front_from_base * odom_t.inverse() * odom_p * tf->second).apply({v.get(i, fx), v.get(i, fy), v.get(i, fz)});
      if (p.z > 1.0) continue;  // above the cab roof: tunnel ceiling, would hide the floor and walls
      uint8_t c[3];
      height_colour(p.z, fi >= 0 ? v.get(i, fi) : 100, c);
      put(p.x, p.y, c);
    }
    ++out->sweeps;
    out->points += v.size();
  }
  // The machine: base_link origin (the joint) and the rear body outline.
  const Pose base_in_front = front_from_base;
  for (double x = -3.2; x <= 0; x += kPx / 2)
    for (double y : {-1.3, 1.3}) {
      const Vec3 p = base_in_front.apply({x, y, 0});
      put(p.x, p.y, machine);
    }
  for (double y = -1.3; y <= 1.3; y += kPx / 2)
    for (double x : {-3.2, 0.0}) {
      const Vec3 p = base_in_front.apply({x, y, 0});
      put(p.x, p.y, machine);
    }
}

}  // namespace

FrameRender render_frame(const std::string& path, double t_s) {
  auto reader = io::McapReader::open(path);
  uint64_t start = 0, end = 0;
  if (reader->statistics()) {
    start = reader->statistics()->message_start_time, end = reader->statistics()->message_end_time;
  } else {
    bool first = true;
    reader->read_messages({}, [&](const io::MessageView& m) {
      if (first) start = m.log_time, first = false;
      end = std::max(end, m.log_time);
    });
  }
  if (!(t_s >= 0) || start + static_cast<uint64_t>(t_s * 1e9) > end)
    throw_bad_input(path + ": --frame " + std::to_string(t_s) + " s is outside the recording (0.." +
                    std::to_string((end - start) * 1e-9) + " s)");
  FrameRender out;
  out.stamp_ns = start + static_cast<uint64_t>(std::llround(t_s * 1e9));
  Inputs in = read_inputs(*reader, out.stamp_ns);
  const int bev_w = static_cast<int>(std::lround((kY1 - kY0) / kPx)), bev_h = static_cast<int>(std::lround((kX1 - kX0) / kPx));
  io::RgbImage cams[2];
  int cam_h = kCameraPanel * 3 / 4;
  for (int c = 0; c < 2; ++c) {
    if (in.camera[c].data.empty()) {
      out.notes.push_back(std::string("no ") + (c ? "rear" : "front") + " camera frame at or before T");
      continue;
    }
    cams[c] = io::decode_jpeg(in.camera[c].data.data(), in.camera[c].data.size(), path + ": camera frame");
    (c ? out.rear_stamp_ns : out.front_stamp_ns) = io::time_to_ns(in.camera[c].header.stamp);
    cam_h = std::max(cam_h, kCameraPanel * cams[c].height / std::max(1, cams[c].width));
  }
  out.width = std::max(2 * kCameraPanel, bev_w);
  out.height = cam_h + bev_h;
  out.rgb.assign(static_cast<size_t>(out.width) * out.height * 3, 20);
  for (int c = 0; c < 2; ++c) {  // nearest-neighbour scaling into the panels
    if (cams[c].pixels.empty()) continue;
    const int ph = kCameraPanel * cams[c].height / cams[c].width;
    for (int y = 0; y < ph; ++y)
      for (int x = 0; x < kCameraPanel; ++x) {
        const int sx = x * cams[c].width / kCameraPanel, sy = y * cams[c].height / ph;
        std::copy_n(&cams[c].pixels[(static_cast<size_t>(sy) * cams[c].width + sx) * 3], 3,
                    &out.rgb[(static_cast<size_t>(y) * out.width + c * kCameraPanel + x) * 3]);
      }
  }
  paint_bev(in, out.stamp_ns, &out, (out.width - bev_w) / 2, cam_h);
  return out;
}

}  // namespace sensvla::sim
