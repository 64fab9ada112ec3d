// Machine kinematics against geometry: the steady turning circle of the
// rear axle equals the distance to the intersection of the two axle lines
// (the instantaneous centre, constructed independently of the model's
// equations), and no command sequence drives a joint past its limits.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sim/machine.h"
#include "sim/rng.h"

namespace sensvla::sim {
namespace {

// Least-squares circle through points (Kasa fit): returns the radius.
double fit_circle(const std::vector<double>& xs, const std::vector<double>& ys, double* cx, double* cy) {
  // Solve [x y 1] [a b c]^T = x^2 + y^2 by normal equations.
  double m[3][4] = {};
  for (size_t i = 0; i < xs.size(); ++i) {
    const double row[3] = {xs[i], ys[i], 1}, rhs = xs[i] * xs[i] + ys[i] * ys[i];
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) m[r][c] += row[r] * row[c];
      m[r][3] += row[r] * rhs;
    }
  }
  for (int p = 0; p < 3; ++p) {
    for (int r = p + 1; r < 3; ++r) {
      const double f = m[r][p] / m[p][p];
      for (int c = p; c < 4; ++c) m[r][c] -= f * m[p][c];
    }
  }
  double sol[3];
  for (int r = 2; r >= 0; --r) {
    double v = m[r][3];
    for (int c = r + 1; c < 3; ++c) v -= m[r][c] * sol[c];
    sol[r] = v / m[r][r];
  }
  *cx = sol[0] / 2, *cy = sol[1] / 2;
  return std::sqrt(sol[2] + *cx * *cx + *cy * *cy);
}

// Instantaneous centre: the rear axle line (through the rear axle, along
// the rear body's y) meets the front axle line (through the front axle,
// along the front body's y).
double axle_line_radius(const MachineParams& p, double gamma) {
  const double rx = -p.lr, ry = 0, fx = p.lf * std::cos(gamma), fy = p.lf * std::sin(gamma);
  // Rear line: (rx, ry) + a (0, 1); front line: (fx, fy) + b (-sin g, cos g).
  const double b = (fx - rx) / std::sin(gamma);
  const double cy = fy + b * std::cos(gamma);
  return std::hypot(0.0, cy - ry);
}

TEST(SimKinematics, TurningRadiusMatchesAxleLineConstruction) {
  for (double gamma : {0.15, 0.35, 0.6}) {
    for (double lf : {1.7, 2.1}) {
      MachineParams p;
      p.lf = lf;
      Machine m(p);
      Command cmd{2.0, gamma, 0, 0};
      for (int i = 0; i < 8000; ++i) m.step(cmd, 0.001, nullptr);  // settle speed and articulation
      std::vector<double> xs, ys;
      for (int i = 0; i < 30000; ++i) {
        m.step(cmd, 0.001, nullptr);
        if (i % 100 == 0) {
          const auto& s = m.state();
          xs.push_back(s.x - p.lr * std::cos(s.yaw)), ys.push_back(s.y - p.lr * std::sin(s.yaw));
        }
      }
      double cx, cy;
      const double r = fit_circle(xs, ys, &cx, &cy);
      const double reference = axle_line_radius(p, gamma);
      EXPECT_NEAR(r, reference, 2e-3 * reference) << "gamma " << gamma << " lf " << lf;
      EXPECT_NEAR(rear_axle_radius(p, gamma), reference, 1e-9);
      EXPECT_NEAR(m.state().articulation, gamma, 1e-6);
      // Positive articulation turns left: the centre is on the left of the path.
      EXPECT_GT(m.state().yaw_rate, 0);
    }
  }
}

TEST(SimKinematics, CurvatureInverse) {
  MachineParams p;
  for (double g : {-0.6, -0.2, 0.05, 0.3, 0.69}) {
    const double kappa = std::copysign(1.0 / rear_axle_radius(p, std::abs(g)), g);
    EXPECT_NEAR(articulation_for_curvature(p, kappa), g, 1e-9);
  }
  EXPECT_DOUBLE_EQ(articulation_for_curvature(p, 10.0), p.max_articulation);
  EXPECT_DOUBLE_EQ(articulation_for_curvature(p, 0.0), 0.0);
}

TEST(SimKinematics, JointLimitsNeverExceeded) {
  MachineParams p;
  Machine m(p);
  Rng rng(7);
  Command cmd;
  double prev_speed = 0;
  for (int i = 0; i < 120000; ++i) {
    if (i % 40 == 0) {  // wild commands well past every limit
      cmd = {rng.uniform(-12, 12), rng.uniform(-2, 2), rng.uniform(-3, 3), rng.uniform(-3, 3)};
    }
    m.step(cmd, 0.001, nullptr);
    const auto& s = m.state();
    ASSERT_LE(std::abs(s.articulation), p.max_articulation + 1e-12);
    ASSERT_LE(std::abs(s.articulation_rate), p.max_articulation_rate + 1e-12);
    ASSERT_GE(s.boom, p.boom_min - 1e-12);
    ASSERT_LE(s.boom, p.boom_max + 1e-12);
    ASSERT_GE(s.bucket, p.bucket_min - 1e-12);
    ASSERT_LE(s.bucket, p.bucket_max + 1e-12);
    ASSERT_LE(std::abs(s.boom_rate), p.boom_max_rate + 1e-12);
    ASSERT_LE(std::abs(s.bucket_rate), p.bucket_max_rate + 1e-12);
    ASSERT_LE(s.speed, p.max_speed + 1e-9);
    ASSERT_GE(s.speed, -p.max_reverse - 1e-9);
    ASSERT_LE(std::abs(s.speed - prev_speed), std::max(p.max_accel, p.max_decel) * 0.001 + 1e-12);
    prev_speed = s.speed;
  }
}

}  // namespace
}  // namespace sensvla::sim
