// Synthetic wheel-loader cloud (see synthetic_cloud.h).
#include "lidar/synthetic_cloud.h"

#include <torch/torch.h>

#include <cmath>
#include <limits>
#include <random>

namespace sensvla::lidar {
namespace {

constexpr float kGround = -1.8f;  // lidar_front sits about 1.8 m above the ground

struct Sampler {
  const LidarConfig& g;
  std::mt19937_64 rng;
  std::uniform_real_distribution<float> unit{0.0f, 1.0f};

  float u() { return unit(rng); }
  float between(double lo, double hi) { return static_cast<float>(lo + (hi - lo) * u()); }

  // Ground return: uniform in range (density ~ 1 / r), uniform in bearing.
  void ground(float* p) {
    double reach = std::hypot(std::max(-g.x_min, g.x_max), std::max(-g.y_min, g.y_max));
    float r = between(1.0, reach), a = between(-M_PI, M_PI);
    p[0] = r * std::cos(a);
    p[1] = r * std::sin(a);
    p[2] = kGround + 0.05f * (u() - 0.5f);
  }
  // A vertical wall ahead, one behind, one to the left.
  void wall(float* p) {
    int which = static_cast<int>(u() * 3);
    float s = u(), h = between(0.0, 4.0);
    if (which == 0) p[0] = static_cast<float>(0.7 * g.x_max), p[1] = static_cast<float>(g.y_min + s * (g.y_max - g.y_min));
    if (which == 1) p[0] = static_cast<float>(0.6 * g.x_min), p[1] = static_cast<float>(0.8 * (g.y_min + s * (g.y_max - g.y_min)));
    if (which == 2) p[0] = static_cast<float>(s * g.x_max), p[1] = static_cast<float>(0.8 * g.y_max);
    p[2] = kGround + h;
  }
  // Three conical piles of 4 m radius and up to 3 m height.
  void pile(float* p) {
    const double cx[3] = {0.4 * g.x_max, 0.25 * g.x_max, 0.4 * g.x_min};
    const double cy[3] = {0.3 * g.y_min, 0.35 * g.y_max, 0.0};
    int which = static_cast<int>(u() * 3);
    float r = 4.0f * std::sqrt(u()), a = between(-M_PI, M_PI);
    p[0] = static_cast<float>(cx[which]) + r * std::cos(a);
    p[1] = static_cast<float>(cy[which]) + r * std::sin(a);
    p[2] = kGround + 3.0f * (1.0f - r / 4.0f);
  }
  void beyond(float* p) {
    p[0] = static_cast<float>(g.x_max + between(0.0, 20.0));
    p[1] = between(g.y_min, g.y_max);
    p[2] = kGround;
  }
};

}  // namespace

torch::Tensor synthetic_cloud(const LidarConfig& grid, int64_t n, uint64_t seed) {
  auto out = torch::empty({n, 5});
  float* p = out.data_ptr<float>();
  Sampler s{grid, std::mt19937_64(seed)};
  for (int64_t i = 0; i < n; ++i, p += 5) {
    float kind = s.u();
    if (kind < 0.60f) {
      s.ground(p);
    } else if (kind < 0.80f) {
      s.wall(p);
    } else if (kind < 0.98f) {
      s.pile(p);
    } else if (kind < 0.99f) {
      s.beyond(p);
    } else {
      p[0] = s.between(grid.x_min, grid.x_max);  // dust in the air
      p[1] = s.between(grid.y_min, grid.y_max);
      p[2] = s.between(kGround, grid.z_max);
    }
    p[3] = s.u();
    p[4] = 0.5f * s.u();
    if (s.u() < 0.001f) p[2] = std::numeric_limits<float>::quiet_NaN();  // a dropped return
  }
  return out;
}

}  // namespace sensvla::lidar
