// Shared pieces of the lidar tests: a small grid whose borders are exact in
// float32, random clouds that exercise every rule of the definition (points
// outside the range, on cell borders, NaN/inf, dense clusters past both
// caps), and exact comparison of two pillar sets.
#pragma once

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <limits>

#include "core/config.h"
#include "lidar/pillars.h"

namespace sensvla::lidar::testing {

// 16 m x 8 m in 0.25 m pillars (64 x 32 cells): every border is a float32.
inline LidarConfig small_lidar_config(int max_points = 4, int max_pillars = 300) {
  LidarConfig c;
  c.x_min = -8;
  c.x_max = 8;
  c.y_min = -4;
  c.y_max = 4;
  c.z_min = -2;
  c.z_max = 2;
  c.pillar_size = 0.25;
  c.max_points_per_pillar = max_points;
  c.max_pillars = max_pillars;
  c.pfn_channels = 8;
  c.layer_nums = {1, 1, 1};
  c.layer_strides = {2, 2, 2};
  c.num_filters = {8, 16, 16};
  c.upsample_strides = {1, 2, 4};
  c.upsample_filters = {8, 8, 8};
  return c;
}

// n points: most uniform over a box 20 % wider than the grid (so some fall
// outside, in x, y and z), some exactly on cell borders, some in tight
// clusters (to exceed max_points), a few NaN / inf.
inline torch::Tensor random_cloud(const LidarConfig& c, int64_t n, uint64_t seed) {
  torch::manual_seed(seed);
  auto u = torch::rand({n, 5});
  auto span = [&](double lo, double hi, const torch::Tensor& t) {
    double w = hi - lo;
    return t * (1.4 * w) + (lo - 0.2 * w);
  };
  auto pts = torch::stack({span(c.x_min, c.x_max, u.select(1, 0)), span(c.y_min, c.y_max, u.select(1, 1)),
                           span(c.z_min, c.z_max, u.select(1, 2)), u.select(1, 3), u.select(1, 4) * 0.5},
                          1)
                 .contiguous();
  auto* p = pts.data_ptr<float>();
  for (int64_t i = 0; i < n; ++i) {
    int64_t kind = i % 10;
    float* q = p + i * 5;
    if (kind == 1) {  // on a border in x and y
      q[0] = static_cast<float>(c.x_min + std::floor((q[0] - c.x_min) / c.pillar_size) * c.pillar_size);
      q[1] = static_cast<float>(c.y_min + std::floor((q[1] - c.y_min) / c.pillar_size) * c.pillar_size);
    } else if (kind == 2 || kind == 3) {  // clusters around a few points
      int64_t anchor = (i / 10) % 7;
      q[0] = static_cast<float>(-1.0 + 0.4 * anchor) + 0.05f * q[3];
      q[1] = static_cast<float>(0.3 * anchor) + 0.05f * q[4];
      q[2] = 0.1f * q[3];
    } else if (i % 97 == 5) {
      q[i % 5] = std::numeric_limits<float>::quiet_NaN();
    } else if (i % 89 == 7) {
      q[(i + 2) % 5] = (i % 2 ? 1 : -1) * std::numeric_limits<float>::infinity();
    }
  }
  return pts;
}

inline void expect_same_pillars(const Pillars& a, const Pillars& b, double tol = 1e-5) {
  ASSERT_EQ(a.coords.sizes(), b.coords.sizes());
  EXPECT_TRUE(torch::equal(a.coords.cpu(), b.coords.cpu()));
  EXPECT_TRUE(torch::equal(a.num_points.cpu(), b.num_points.cpu()));
  ASSERT_EQ(a.features.sizes(), b.features.sizes());
  EXPECT_TRUE(torch::allclose(a.features.cpu(), b.features.cpu(), tol, tol))
      << "max difference " << (a.features.cpu() - b.features.cpu()).abs().max().item<float>();
  EXPECT_EQ(a.stats.points_in, b.stats.points_in);
  EXPECT_EQ(a.stats.non_finite, b.stats.non_finite);
  EXPECT_EQ(a.stats.out_of_range, b.stats.out_of_range);
  EXPECT_EQ(a.stats.over_point_cap, b.stats.over_point_cap);
  EXPECT_EQ(a.stats.in_dropped_pillars, b.stats.in_dropped_pillars);
  EXPECT_EQ(a.stats.pillars_dropped, b.stats.pillars_dropped);
}

}  // namespace sensvla::lidar::testing
