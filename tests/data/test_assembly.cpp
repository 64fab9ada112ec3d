// Sample assembly against analytic references: a static wall seen from a
// machine driving a circle lands at the same lidar_front coordinates in every
// sweep after ego-motion compensation; (dx, dy) of the circle equal the
// closed form; state and history come from the ticks they should.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "data/assembler.h"
#include "data/recording.h"
#include "data/sample.h"
#include "data/sync.h"
#include "data_test_util.h"
#include "test_util.h"

namespace sensvla::data {
namespace {

using testing::Fixture;
using testing::kBaseNs;
using testing::kMs;

std::shared_ptr<const Recording> record(const Fixture& f, const std::string& path) {
  testing::write_fixture(path, f);
  return std::make_shared<const Recording>(load_recording(path));
}

// Where wall point j must appear: in lidar_front at t0, computed with plain
// planar trigonometry from the fixture's circle (independent of geometry.h).
void expected_in_lf(const Fixture& f, int64_t t0, int j, double* x, double* y, double* z) {
  const auto p = testing::circle_pose(f, t0);
  double wx, wy, wz;
  testing::wall_point(j, f.points_per_sweep, &wx, &wy, &wz);
  const double bx = std::cos(p.yaw) * (wx - p.x) + std::sin(p.yaw) * (wy - p.y);
  const double by = -std::sin(p.yaw) * (wx - p.x) + std::cos(p.yaw) * (wy - p.y);
  *x = bx - f.front_x;
  *y = by;
  *z = wz - 1.5;
}

TEST(Assembly, StaticWallLandsInPlaceInEverySweep) {
  testing::TempDir dir;
  Fixture f;
  auto r = record(f, dir.file("wall.mcap"));
  SampleAssembler assembler(r, DataConfig{});
  const int64_t t0 = kBaseNs + 3000 * kMs;
  Sample s;
  assembler.assemble(t0, &s);
  // 5 sweeps per lidar start in (2.5, 3.0]; points after t0 are left out.
  ASSERT_GT(s.point_count(), 8 * f.points_per_sweep);
  double worst = 0, raw_spread = 0;
  for (int64_t i = 0; i < s.point_count(); ++i) {
    const float* p = s.points.data() + i * 5;
    const int j = static_cast<int>(std::lround(p[3]));  // intensity = wall point id
    double x, y, z;
    expected_in_lf(f, t0, j, &x, &y, &z);
    worst = std::max(worst, std::hypot(p[0] - x, p[1] - y, p[2] - z));
    EXPECT_GE(p[4], 0.f);
    EXPECT_LE(p[4], 0.5f + 0.1f);
  }
  EXPECT_LT(worst, 2e-3) << "m; lidar noise is ~2 cm, the fixture has none";
  // The test can fail: uncompensated, the same wall point moves by metres between sweeps.
  auto a = testing::wall_sweep(f, 0, t0 - 400 * kMs, "lidar_front"), b = testing::wall_sweep(f, 0, t0, "lidar_front");
  io::PointCloudView va(a), vb(b);
  raw_spread = std::hypot(va.get(0, 0) - vb.get(0, 0), va.get(0, 1) - vb.get(0, 1));
  EXPECT_GT(raw_spread, 0.5);
}

TEST(Assembly, LidarLagsAreT0MinusPointTime) {
  testing::TempDir dir;
  Fixture f;
  auto r = record(f, dir.file("lag.mcap"));
  SampleAssembler assembler(r, DataConfig{});
  const int64_t t0 = kBaseNs + 3000 * kMs;
  Sample s;
  assembler.assemble(t0, &s);
  // Front sweeps start at 5 ms + k*100 ms: the newest starts at 2.905 s, so
  // its first point has lag 95 ms; the oldest kept sweep starts at 2.505 s.
  float min_lag = 1, max_lag = 0;
  for (int64_t i = 0; i < s.point_count(); ++i) {
    min_lag = std::min(min_lag, s.points[i * 5 + 4]);
    max_lag = std::max(max_lag, s.points[i * 5 + 4]);
  }
  EXPECT_NEAR(max_lag, 0.495, 1e-6);
  EXPECT_GE(min_lag, 0.f);
  EXPECT_LT(min_lag, 0.01f);  // the rear sweep of 2.925 s reaches t0 - 5 ms
}

TEST(Assembly, DisplacementsOfACircleMatchTheClosedForm) {
  testing::TempDir dir;
  Fixture f;
  f.speed = 3.0;
  f.yaw_rate = -0.4;  // turning right
  auto r = record(f, dir.file("circle.mcap"));
  const DataConfig c;
  const int64_t t0 = kBaseNs + 2400 * kMs;
  Sample s;
  assemble_lowdim(*r, t0, c, &s);
  ASSERT_EQ(s.actions.size(), 60u);
  const double radius = f.speed / f.yaw_rate;
  double sum_x = 0, sum_y = 0;
  for (int k = 0; k < 10; ++k) {
    // Relative heading phi_k = yaw_rate * 0.2 s * k; position in the step-0 frame: R (sin phi, 1 - cos phi).
    const double p0 = f.yaw_rate * 0.2 * k, p1 = f.yaw_rate * 0.2 * (k + 1);
    const double dx = radius * (std::sin(p1) - std::sin(p0)), dy = radius * (std::cos(p0) - std::cos(p1));
    EXPECT_NEAR(s.actions[k * 6 + 2], dx, 1e-5) << "step " << k;
    EXPECT_NEAR(s.actions[k * 6 + 3], dy, 1e-5) << "step " << k;
    EXPECT_NEAR(s.actions[k * 6 + 0], 3.0, 1e-6);
    // articulation encodes the tick number: step k is tick 60 + 5k
    EXPECT_NEAR(s.actions[k * 6 + 1], 0.1 + 1e-3 * (60 + 5 * k), 1e-6);
    sum_x += s.actions[k * 6 + 2];
    sum_y += s.actions[k * 6 + 3];
  }
  // The running sum is the 2 s path: the chord of the arc.
  const double phi = f.yaw_rate * 2.0;
  EXPECT_NEAR(sum_x, radius * std::sin(phi), 1e-4);
  EXPECT_NEAR(sum_y, radius * (1 - std::cos(phi)), 1e-4);
}

TEST(Assembly, StateAndHistoryComeFromTheirTicks) {
  testing::TempDir dir;
  Fixture f;
  auto r = record(f, dir.file("state.mcap"));
  const int64_t t0 = kBaseNs + 2800 * kMs;
  Sample s;
  assemble_lowdim(*r, t0, DataConfig{}, &s);
  EXPECT_NEAR(s.state[0], f.speed, 1e-6);
  EXPECT_NEAR(s.state[1], f.yaw_rate, 1e-6);
  // imu_front wz = yaw_rate + 1e-6 * (ms since start): identifies the sample's time.
  EXPECT_NEAR(s.state[7], f.yaw_rate + 1e-6 * 2800, 1e-7);
  EXPECT_NEAR(s.state[2 + 6 * 2 + 0], 0.2, 1e-6);  // imu_cab ax = 0.1 * 2
  ASSERT_EQ(s.history.size(), 200u);
  for (int k = 0; k < 10; ++k) {
    const double ms = 2800 - 200 * (10 - k);  // oldest first
    EXPECT_NEAR(s.history[k * 20 + 7], f.yaw_rate + 1e-6 * ms, 1e-7) << "history step " << k;
  }
  EXPECT_EQ(s.prompt, "load the truck");
  EXPECT_EQ(s.task_group, "loading");
}

TEST(Assembly, OdometryIsInterpolatedBetweenSamples) {
  testing::TempDir dir;
  Fixture f;
  auto r = record(f, dir.file("interp.mcap"));
  // Half-way between two 25 Hz samples the pose lies on the chord; its
  // heading is exactly half-way (slerp), its position within v*w*dt^2/8 of the arc.
  const int64_t t = kBaseNs + 3020 * kMs;
  const Pose p = odom_pose_at(*r, t);
  const auto exact = testing::circle_pose(f, t);
  EXPECT_NEAR(yaw_of(p.rotation), exact.yaw, 1e-9);
  EXPECT_NEAR(std::hypot(p.translation[0] - exact.x, p.translation[1] - exact.y), 0, 2 * 0.3 * 0.04 * 0.04 / 8 + 1e-9);
}

TEST(Assembly, CamerasDecodeFromJpegAndRawImage) {
  testing::TempDir dir;
  Fixture f;
  f.raw_front_camera = true;
  auto r = record(f, dir.file("cams.mcap"));
  SampleAssembler assembler(r, DataConfig{});
  Sample s;
  assembler.assemble(kBaseNs + 3000 * kMs, &s, /*with_lidar=*/false);
  EXPECT_TRUE(s.points.empty());
  for (const auto& img : s.cameras) {
    EXPECT_EQ(img.width, 16);
    EXPECT_EQ(img.height, 12);
  }
  // The raw view is bit exact; the JPEG one within compression error.
  int worst = 0;
  for (size_t k = 0; k < s.cameras[0].pixels.size(); ++k) {
    EXPECT_EQ(s.cameras[0].pixels[k], static_cast<uint8_t>(k * 7));
    worst = std::max(worst, std::abs(int(s.cameras[1].pixels[k]) - int(s.cameras[0].pixels[k])));
  }
  EXPECT_GT(worst, 0);  // it really was the JPEG path
}

}  // namespace
}  // namespace sensvla::data
