// The two presets. Mount positions are those of a mid-size loader: cab roof
// 3.5 m up just behind the joint, the rear lidar and camera above the
// counterweight facing back.
#include "sim/presets.h"

#include "core/error.h"

namespace sensvla::sim {
namespace {

constexpr double kDeg = M_PI / 180;

void common_mounts(Preset& p) {
  p.lidar_front.mount = {{-0.6, 0.0, 3.6}, 0.0, 0.0};
  p.lidar_rear.mount = {{-3.0, 0.0, 2.9}, M_PI, 0.0};
  p.camera_front.mount = {{-0.4, 0.0, 3.3}, 0.0, 12 * kDeg};
  p.camera_rear.mount = {{-3.1, 0.0, 2.7}, M_PI, 15 * kDeg};
  p.imu_front = {{1.0, 0.0, 1.2}, 0.0, 0.0};
  p.imu_rear = {{-2.5, 0.0, 1.2}, 0.0, 0.0};
  p.imu_cab = {{-1.5, 0.3, 2.6}, 0.0, 0.0};
}

}  // namespace

Preset demo_preset() {
  Preset p;
  p.name = "demo";
  p.lidar_front = LidarSpec{};  // 16 x 512 x 10 Hz: 82k rays per lidar-second
  p.lidar_rear = LidarSpec{};
  p.camera_front = CameraSpec{};  // 128x96; the tiny model resizes views to 224x224 anyway
  p.camera_rear = CameraSpec{};
  common_mounts(p);
  return p;
}

Preset paper_preset() {
  Preset p;
  p.name = "paper";
  // A 64-channel, 45 deg vertical FOV unit at 1024 columns (OS1-64 class).
  for (LidarSpec* l : {&p.lidar_front, &p.lidar_rear}) {
    l->channels = 64, l->vfov_min_deg = -22.5, l->vfov_max_deg = 22.5, l->columns = 1024;
    l->max_range = 120, l->range_noise = 0.015, l->dropout = 0.01;
  }
  for (CameraSpec* c : {&p.camera_front, &p.camera_rear}) {
    c->width = 640, c->height = 480, c->hfov_deg = 90, c->noise = 1.5, c->jpeg_quality = 90;
  }
  common_mounts(p);
  return p;
}

Preset preset_by_name(const std::string& name) {
  if (name == "demo") return demo_preset();
  if (name == "paper") return paper_preset();
  throw_bad_input("--preset: expected 'demo' or 'paper', got '" + name + "'");
}

}  // namespace sensvla::sim
