// Sensor models: spinning lidar, ray-cast RGB camera, IMU.
//
// Lidar points are reported the way a real spinning unit reports them: in
// the sensor frame *at each firing's own time* (no motion compensation),
// with t = seconds since the sweep start (the header stamp), so the machine
// moving during the 100 ms sweep shows in the data and t lets a consumer
// undo it. Columns fire counter-clockwise from the sensor's +x axis.
//
// Cameras use the ROS optical frame (z forward, x right, y down) and the
// pinhole model of their CameraInfo: pixel (u, v) with integer coordinates
// at pixel centres, u = fx * x / z + cx, cx = (width - 1) / 2.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "sim/presets.h"
#include "sim/rng.h"
#include "sim/world.h"

namespace sensvla::sim {

// base_link <- sensor for a lidar/IMU mount (x forward, z up).
Pose mount_pose(const Mount& m);
// base_link <- optical frame for a camera mount.
Pose camera_mount_pose(const Mount& m);

struct LidarPoint {
  float x, y, z;      // sensor frame at firing time, m
  float intensity;    // 0..255
  float t;            // s since the sweep start
  uint16_t ring;      // 0 = lowest beam
};

// One sweep starting at the pose pose_at(0); pose_at(dt) is world <- sensor
// dt seconds into the sweep. fans: each beam's static cast starts where the
// beam below it in the column bounds its first hit (exact over terrain and
// pile, World::fan_bounded()); false casts every beam from the sensor, the
// reference the tests hold the bounded sweep to.
void lidar_sweep(const LidarSpec& spec, const World& world, const std::function<Pose(double)>& pose_at,
                 int segment_hint, Rng& rng, std::vector<LidarPoint>* out, bool fans = true);
// Beam elevation of channel `ring` (rad) and azimuth of `column` (rad).
double lidar_elevation(const LidarSpec& spec, int ring);
double lidar_azimuth(const LidarSpec& spec, int column);

struct Intrinsics {
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
};
Intrinsics camera_intrinsics(const CameraSpec& spec);

// A light source: headlights underground (the sun lights surface scenes).
struct Spot {
  Vec3 position, direction;  // world frame, direction unit
  double cos_half = 0.7;     // cone half-angle cosine
  double power = 60;         // irradiance at 1 m on axis (relative units)
};

// Whether a spot can light nothing the camera sees: every visible point is
// in front of the image plane, and the whole cone lies behind it when its
// apex does and its axis is at least 90 deg + its half-angle from the
// optical axis (the front camera and the reversing lights, the rear camera
// and the headlights). Both renderers leave such spots out.
bool spot_behind_camera(const Spot& s, const Pose& world_from_optical);

// Renders (height, width, 3) 8-bit RGB into *rgb (camera.cpp). Objects
// (boxes, spheres, cylinders) are ray cast at every pixel. The static scene
// (terrain, pile, tunnel) is cast exactly on a lattice of 8 x 8 pixel blocks
// whose corners are refined to 4 x 4, 2 x 2 and then single pixels wherever
// the corners disagree (a miss beside a hit, another material, or a corner
// off the plane of another; stricter for the 8 x 8 blocks, which only fill
// on near-planar ground); inside a block whose corners agree, each pixel's
// static hit is the weighted intersection of its ray with the corners'
// tangent planes. docs/sim.md gives the error against the exact image.
// *static_casts (optional) receives the number of pixels cast exactly.
// fans: a pixel column is a fan of rays (World::fan_bounded()), so over
// terrain and pile each exact cast starts where the nearest cast pixel
// below it in its column bounds its first hit; false casts from the camera
// (the same image; the tests hold the two equal).
void render_camera(const CameraSpec& spec, const Pose& world_from_optical, const World& world,
                   const std::vector<Spot>& lights, int segment_hint, Rng& rng, std::vector<uint8_t>* rgb,
                   int* static_casts = nullptr, bool fans = true);
// The same image with the full ray cast at every pixel: the reference for
// the tests and the benchmark. Both draw the sensor noise in the same order,
// so where their hits agree their pixels are identical.
void render_camera_exact(const CameraSpec& spec, const Pose& world_from_optical, const World& world,
                         const std::vector<Spot>& lights, int segment_hint, Rng& rng, std::vector<uint8_t>* rgb);

// How two RGB images of one size differ, per pixel by the largest channel
// difference: its mean (8-bit levels) and the share of pixels above
// `threshold` (how the lattice renderer is held to the exact one).
struct ImageDifference {
  double mean = 0, share_above = 0;
};
ImageDifference image_difference(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b, int threshold);

// Eight views of the demo front camera (noise off) from a scene's start:
// headings 45 deg apart on a loading site, forward and back along a tunnel
// (with a headlight). The bench and the tests compare the two renderers on
// them, so their figures are of the same frames.
struct CameraView {
  CameraSpec spec;
  Pose world_from_optical;
  std::vector<Spot> lights;
};
std::vector<CameraView> camera_check_views(const World& world, double start_x, double start_y, double start_yaw);

struct ImuBias {
  Vec3 accel, gyro;
  static ImuBias draw(const ImuSpec& spec, Rng& rng);
};
struct ImuReading {
  Vec3 accel;  // specific force in the IMU frame (reads +9.81 z at rest), m/s^2
  Vec3 gyro;   // angular rate in the IMU frame, rad/s
};
// From three world poses of the IMU h seconds apart (ending at time t).
ImuReading imu_read(const ImuSpec& spec, const Pose& p0, const Pose& p1, const Pose& p2, double h, double speed,
                    double t, const ImuBias& bias, Rng& rng);

}  // namespace sensvla::sim
