// Camera and IMU models against their definitions: a small bright sphere at
// a known 3-D point appears on the pixel the CameraInfo intrinsics and the
// mount extrinsics project it to; an IMU at rest reads +g along its up
// axis (rotated by its tilt), and a known rotation rate reads back.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "sim/presets.h"
#include "sim/rng.h"
#include "sim/scene.h"
#include "sim/camera.h"
#include "sim/sensors.h"
#include "sim_test_util.h"

namespace sensvla::sim {
namespace {

TEST(SimCamera, KnownPointLandsOnItsProjectedPixel) {
  CameraSpec spec;
  spec.width = 160, spec.height = 120, spec.noise = 0;
  spec.mount = {{-0.4, 0.2, 3.3}, 0.2, 0.15};
  const Pose base{rot_z(0.7), {3, -2, 0}};
  const Pose world_from_cam = base * camera_mount_pose(spec.mount);
  const Intrinsics k = camera_intrinsics(spec);
  Rng rng(1);
  for (int trial = 0; trial < 6; ++trial) {
    // A point in front of the camera, away from the image border.
    const Vec3 pc{rng.uniform(-2, 2), rng.uniform(-1.5, 1.5), rng.uniform(8, 14)};
    const Vec3 pw = world_from_cam.apply(pc);
    World sky;  // sky only; the same with the marker: the pixels that differ are its silhouette
    sky.underground = false;
    sky.finalize();
    World w = sky;
    w.spheres.push_back({pw, 0.3, Material::DumpTarget});
    w.finalize();
    std::vector<uint8_t> rgb, empty;
    render_camera(spec, world_from_cam, w, {}, 0, rng, &rgb);
    render_camera(spec, world_from_cam, sky, {}, 0, rng, &empty);
    double su = 0, sv = 0, n = 0;
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u) {
        const size_t i = (static_cast<size_t>(v) * k.width + u) * 3;
        if (rgb[i] != empty[i] || rgb[i + 1] != empty[i + 1] || rgb[i + 2] != empty[i + 2]) su += u, sv += v, n += 1;
      }
    ASSERT_GT(n, 0) << trial;
    // Pinhole projection with the CameraInfo K (pixel centres at integers).
    const double u_ref = k.fx * pc.x / pc.z + k.cx, v_ref = k.fy * pc.y / pc.z + k.cy;
    EXPECT_NEAR(su / n, u_ref, 0.35) << trial;  // centroid of a disc ~4 px across
    EXPECT_NEAR(sv / n, v_ref, 0.35) << trial;
  }
}

// The lattice renderer against the exact per-pixel cast, noise off, on a
// loading site and in a tunnel at eight headings each: the images may
// differ only on the few pixels where a block's corners missed a detail
// (measured: mean 0.09 and 0.02 levels, 0.23 % and 0.02 % of pixels off by
// more than 8), and the lattice must cast well under half of the pixels.
TEST(SimCamera, LatticeRenderMatchesTheExactRender) {
  for (Scenario sc : {Scenario::Loading, Scenario::Driving}) {
    Rng scene_rng(7);
    const Scene scene = make_scene(sc, scene_rng, 60);
    double diff = 0, off = 0, casts = 0, pixels = 0;
    for (const CameraView& v : camera_check_views(scene.world, scene.start_x, scene.start_y, scene.start_yaw)) {
      std::vector<uint8_t> fast, exact;
      Rng r1(3), r2(3);
      int n_cast = 0;
      render_camera(v.spec, v.world_from_optical, scene.world, v.lights, 0, r1, &fast, &n_cast);
      render_camera_exact(v.spec, v.world_from_optical, scene.world, v.lights, 0, r2, &exact);
      ASSERT_EQ(fast.size(), exact.size());
      const ImageDifference d = image_difference(fast, exact, 8);
      casts += n_cast, diff += d.mean, off += d.share_above, pixels += fast.size() / 3.0;
    }
    EXPECT_LT(diff / 8, 0.4) << scenario_name(sc);  // means over the eight headings
    EXPECT_LT(off / 8, 0.01) << scenario_name(sc);
    EXPECT_LT(casts / pixels, 0.4) << scenario_name(sc);
  }
}

// Pixel columns as fans: each cast starting from the bound of the pixel
// cast below it must give the image casting from the camera gives, on
// loading sites (three scenes, eight headings each, the machine tilted up
// to ~6 deg, a pile dug into). In a tunnel the bound is off.
TEST(SimCamera, ColumnFansGiveTheSameImage) {
  int bounded_views = 0;
  for (uint64_t seed : {7, 8, 9}) {
    Rng scene_rng(seed);
    Scene scene = make_scene(Scenario::Loading, scene_rng, 60);
    World& w = scene.world;
    Rng rng(seed);
    for (int k = 0; k < 4; ++k)
      w.dig(scene.site.pile_x - 6 + rng.uniform(-1, 1), scene.site.pile_y + rng.uniform(-3, 3), 0, 1.4, 1.3,
            w.ground_height(scene.site.pile_x - 6, scene.site.pile_y) + rng.uniform(0.2, 1.5), 3.0);
    for (CameraView& v : camera_check_views(w, scene.start_x, scene.start_y, scene.start_yaw)) {
      v.world_from_optical.R = rot_ypr(0, rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1)) * v.world_from_optical.R;
      std::vector<uint8_t> fans, every;
      Rng r1(3), r2(3);
      int casts_fans = 0, casts_every = 0;
      render_camera(v.spec, v.world_from_optical, w, v.lights, 0, r1, &fans, &casts_fans, true);
      render_camera(v.spec, v.world_from_optical, w, v.lights, 0, r2, &every, &casts_every, false);
      ASSERT_EQ(fans, every) << seed;
      EXPECT_EQ(casts_fans, casts_every);
      bounded_views += w.fan_bounded(v.world_from_optical.t, -1.0 * v.world_from_optical.R.column(1));
    }
  }
  EXPECT_GE(bounded_views, 16);  // of 24 (measured 18): the bound was in use
}

// A camera on the ground: the lower half of the image hits at t = 0, where
// a block has no tangent plane to fill from (a tunnel camera grazing a wall
// once filled such blocks with NaN depths and crashed). The lattice must
// cast them instead and give the exact image.
TEST(SimCamera, CameraOnASurfaceRendersLikeTheExactCast) {
  World w = testing::flat_world();
  w.finalize();
  CameraSpec spec;
  spec.noise = 0;
  const Pose cam = camera_mount_pose({{0, 0, 0}, 0.3, 0.35});
  std::vector<uint8_t> fast, exact;
  Rng r1(1), r2(1);
  render_camera(spec, cam, w, {}, 0, r1, &fast);
  render_camera_exact(spec, cam, w, {}, 0, r2, &exact);
  ASSERT_EQ(fast.size(), exact.size());
  EXPECT_EQ(image_difference(fast, exact, 8).share_above, 0.0);
}

// A spot left out as behind the camera must light no point in front of
// the image plane: random cameras and spots, and for each culled spot
// random points in front of the camera all outside its cone. The
// machine's reversing lights are culled for the front camera.
TEST(SimCamera, SpotsBehindTheCameraLightNothingInView) {
  Rng rng(21);
  int culled = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const Pose cam{rot_ypr(rng.uniform(-M_PI, M_PI), rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3)),
                   {rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(0, 4)}};
    const Vec3 dir = normalized({rng.normal(), rng.normal(), rng.normal()});
    const Spot s{cam.apply({rng.uniform(-4, 4), rng.uniform(-4, 4), rng.uniform(-4, 1)}), dir, std::cos(rng.uniform(0.2, 1.2)), 1};
    if (!spot_behind_camera(s, cam)) continue;
    ++culled;
    for (int k = 0; k < 200; ++k) {
      const Vec3 p = cam.apply({rng.uniform(-30, 30), rng.uniform(-30, 30), rng.uniform(1e-3, 60)});  // optical z > 0
      const Vec3 l = normalized(p - s.position);
      ASSERT_LE(dot(l, s.direction), s.cos_half) << trial;
    }
  }
  EXPECT_GT(culled, 200);
  // The rear reversing light (at the counterweight, aimed back and down) and the front camera.
  const Pose base{rot_z(0.3), {2, 1, 0}};
  const Pose front = base * camera_mount_pose(demo_preset().camera_front.mount);
  const Pose rear = base * camera_mount_pose(demo_preset().camera_rear.mount);
  const Spot reversing{base.apply({-3.3, 0.8, 2.2}), base.rotate(normalized({-1, 0, -0.2})), std::cos(0.6), 2.5};
  const Spot headlight{base.apply({0.0, 0.8, 3.1}), base.rotate(normalized({1, 0, -0.15})), std::cos(0.75), 12};
  EXPECT_TRUE(spot_behind_camera(reversing, front));
  EXPECT_FALSE(spot_behind_camera(headlight, front));
  EXPECT_TRUE(spot_behind_camera(headlight, rear));
  EXPECT_FALSE(spot_behind_camera(reversing, rear));
}

// The IMUs' noise normal (ziggurat) against N(0, 1): moments, the share
// beyond 1, 2 and 3 sigma, and tails beyond the 3.44 sigma of its base layer.
TEST(SimNoise, FastNormalFollowsTheNormalLaw) {
  Rng rng(12);
  const int n = 2000000;
  double s1 = 0, s2 = 0, s4 = 0;
  int beyond[3] = {0, 0, 0}, tail = 0;
  for (int i = 0; i < n; ++i) {
    const double x = rng.fast_normal();
    s1 += x, s2 += x * x, s4 += x * x * x * x;
    for (int k = 0; k < 3; ++k) beyond[k] += std::abs(x) > k + 1;
    tail += std::abs(x) > 3.6;
  }
  const double mean = s1 / n, var = s2 / n - mean * mean;
  EXPECT_NEAR(mean, 0, 5 / std::sqrt(double(n)));
  EXPECT_NEAR(var, 1, 0.004);
  EXPECT_NEAR(s4 / n, 3, 0.03);  // kurtosis of the normal
  const double ref[3] = {0.317311, 0.0455003, 0.0026998};  // P(|x| > k), k = 1, 2, 3
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(double(beyond[k]) / n, ref[k], 5 * std::sqrt(ref[k] / n)) << k;
  EXPECT_NEAR(double(tail) / n, 3.182e-4, 5 * std::sqrt(3.182e-4 / n));  // P(|x| > 3.6)
}

// The camera's pixel noise and the lidar's range and intensity noise
// (Rng::bounded_normal), the centred sum of a draw's eight bytes,
// against its exact law (eight uniform bytes convolved here, not by the
// bit arithmetic under test): unit variance, the share beyond 1, 2 and 3
// sigma, nothing beyond 1020 / sqrt(43690); and a frame's batch is the very
// draws bounded_normal() makes one by one, leaving the stream where they do.
TEST(SimNoise, BoundedNormalFollowsTheSumOfEightBytes) {
  std::vector<double> law{1.0};  // P(sum = s) of k bytes
  for (int k = 0; k < 8; ++k) {
    std::vector<double> next(law.size() + 255, 0.0);
    for (size_t s = 0; s < law.size(); ++s)
      for (int b = 0; b < 256; ++b) next[s + b] += law[s] / 256;
    law = next;
  }
  const double scale = 1 / std::sqrt(8 * (256.0 * 256 - 1) / 12);
  double ref[3] = {0, 0, 0};
  for (size_t s = 0; s < law.size(); ++s)
    for (int k = 0; k < 3; ++k) ref[k] += std::abs((double(s) - 1020) * scale) > k + 1 ? law[s] : 0;
  EXPECT_NEAR(ref[2], 0.00164, 0.00001);  // lighter-tailed than the normal's 0.0027

  Rng one(31), batch(31);
  std::vector<double> drawn(2000000);
  batch.bounded_normals(drawn.data(), drawn.size());
  double s1 = 0, s2 = 0, largest = 0;
  int beyond[3] = {0, 0, 0};
  for (size_t i = 0; i < drawn.size(); ++i) {
    const double x = one.bounded_normal();
    ASSERT_EQ(x, drawn[i]) << i;
    s1 += x, s2 += x * x, largest = std::max(largest, std::abs(x));
    for (int k = 0; k < 3; ++k) beyond[k] += std::abs(x) > k + 1;
  }
  EXPECT_EQ(one.next(), batch.next());
  Rng words(31);  // the draws again, their bytes summed one by one
  for (size_t i = 0; i < 1000; ++i) {
    const uint64_t w = words.next();
    int sum = 0;
    for (int b = 0; b < 8; ++b) sum += static_cast<int>((w >> (8 * b)) & 255);
    ASSERT_DOUBLE_EQ(drawn[i], (sum - 1020) * scale) << i;
  }
  const double n = double(drawn.size()), mean = s1 / n;
  EXPECT_NEAR(mean, 0, 5 / std::sqrt(n));
  EXPECT_NEAR(s2 / n - mean * mean, 1, 0.004);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(beyond[k] / n, ref[k], 5 * std::sqrt(ref[k] / n)) << k;
  EXPECT_LE(largest, 1020 * scale);
  EXPECT_GT(largest, 3.8);  // the tails are there, only lighter
}

TEST(SimCamera, IntrinsicsFollowTheFieldOfView) {
  CameraSpec spec;
  spec.width = 200, spec.height = 100, spec.hfov_deg = 90;
  const Intrinsics k = camera_intrinsics(spec);
  EXPECT_NEAR(k.fx, 100, 1e-9);  // tan(45 deg) = 1
  EXPECT_NEAR(k.cx, 99.5, 1e-12);
  EXPECT_NEAR(k.cy, 49.5, 1e-12);
}

TEST(SimImu, AtRestReadsGravity) {
  ImuSpec spec;
  spec.accel_noise = spec.gyro_noise = spec.vibration = 0;
  const ImuBias zero;
  Rng rng(2);
  const Pose level{rot_z(1.1), {4, 5, 0.3}};
  ImuReading r = imu_read(spec, level, level, level, 0.01, 0, 0.5, zero, rng);
  EXPECT_NEAR(r.accel.x, 0, 1e-12);
  EXPECT_NEAR(r.accel.y, 0, 1e-12);
  EXPECT_NEAR(r.accel.z, 9.80665, 1e-12);
  EXPECT_NEAR(norm(r.gyro), 0, 1e-12);
  // Pitched nose-down by 0.2 rad: gravity leans onto -x... specific force +g
  // in the world is (0, 0, g); in the body it is R^T (0, 0, g).
  const Pose tilted{rot_ypr(0.3, 0.2, -0.1), {0, 0, 0}};
  r = imu_read(spec, tilted, tilted, tilted, 0.01, 0, 0.5, zero, rng);
  const Vec3 ref = tilted.R.transposed() * Vec3{0, 0, 9.80665};
  EXPECT_NEAR(r.accel.x, ref.x, 1e-12);
  EXPECT_NEAR(r.accel.y, ref.y, 1e-12);
  EXPECT_NEAR(r.accel.z, ref.z, 1e-12);
  EXPECT_NEAR(r.accel.x, -9.80665 * std::sin(0.2), 1e-9);  // nose down: -x reads +g sin(pitch)
}

TEST(SimImu, NoisyAtRestAveragesToGravityPlusBias) {
  ImuSpec spec;  // preset noise, bias, vibration
  Rng rng(4);
  const ImuBias bias = ImuBias::draw(spec, rng);
  const Pose level{Mat3{}, {0, 0, 0}};
  Vec3 mean;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    mean = mean + imu_read(spec, level, level, level, 0.01, 0, i * 0.01 + 0.0037, bias, rng).accel;
  }
  mean = (1.0 / n) * mean;
  const double tol = 4 * spec.accel_noise / std::sqrt(n) + 0.01;  // vibration averages out
  EXPECT_NEAR(mean.x, bias.accel.x, tol);
  EXPECT_NEAR(mean.y, bias.accel.y, tol);
  EXPECT_NEAR(mean.z, 9.80665 + bias.accel.z, tol);
}

TEST(SimImu, ConstantYawRateAndCentripetalAcceleration) {
  ImuSpec spec;
  spec.accel_noise = spec.gyro_noise = spec.vibration = 0;
  Rng rng(3);
  // Circle of radius 10 m at 0.3 rad/s, IMU x along the tangent.
  const double r = 10, w = 0.3, h = 0.01;
  auto pose = [&](double t) { return Pose{rot_z(w * t + M_PI / 2), {r * std::cos(w * t), r * std::sin(w * t), 0}}; };
  const ImuReading m = imu_read(spec, pose(1 - 2 * h), pose(1 - h), pose(1), h, 3, 1, ImuBias{}, rng);
  EXPECT_NEAR(m.gyro.z, w, 1e-6);
  EXPECT_NEAR(m.accel.y, w * w * r, 2e-3);  // towards the centre = body left
  EXPECT_NEAR(m.accel.z, 9.80665, 1e-9);
}

}  // namespace
}  // namespace sensvla::sim
