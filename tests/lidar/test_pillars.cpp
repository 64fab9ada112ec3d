// Pillariser: the CPU fast path and the tensor-op path against the naive
// reference on random clouds (outside points, cell borders, NaN/inf, both
// caps), plus analytic cases for each rule of the definition.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <limits>

#include "lidar/pillars.h"
#include "lidar/pillars_reference.h"
#include "lidar_test_util.h"
#include "test_util.h"

namespace sensvla::lidar {
namespace {

using testing::expect_same_pillars;
using testing::random_cloud;
using testing::small_lidar_config;

torch::Tensor cloud(std::initializer_list<std::array<float, 5>> rows) {
  auto t = torch::empty({static_cast<int64_t>(rows.size()), 5});
  int64_t i = 0;
  for (const auto& r : rows) {
    for (int d = 0; d < 5; ++d) t[i][d] = r[d];
    ++i;
  }
  return t;
}

TEST(Pillars, CpuAndTensorMatchReferenceOnRandomClouds) {
  for (uint64_t seed : {1, 2, 3}) {
    auto config = small_lidar_config(4, 300);
    Pillariser pillariser(config);
    auto points = random_cloud(config, 6000, seed);
    auto reference = pillarise_reference(pillariser.grid(), points);
    // The cloud must exercise every rule, or the comparison proves little.
    EXPECT_GT(reference.stats.non_finite, 0);
    EXPECT_GT(reference.stats.out_of_range, 0);
    EXPECT_GT(reference.stats.over_point_cap, 0);
    EXPECT_GT(reference.stats.pillars_dropped, 0);
    expect_same_pillars(pillariser.run_cpu(points), reference);
    expect_same_pillars(pillariser.run_tensor(points), reference);
  }
}

TEST(Pillars, BatchedCloudsMatchReference) {
  auto config = small_lidar_config(3, 200);
  Pillariser pillariser(config);
  auto points = random_cloud(config, 5000, 7);
  // Sample 2 stays empty: the batch size, not the indices, sets the batch.
  auto batch = torch::randint(0, 2, {5000}, torch::kInt64);
  batch.slice(0, 0, 1000).fill_(3);
  auto reference = pillarise_reference(pillariser.grid(), points, batch, 4);
  auto cpu = pillariser.run_cpu(points, batch, 4);
  expect_same_pillars(cpu, reference);
  expect_same_pillars(pillariser.run_tensor(points, batch, 4), reference);
  EXPECT_EQ(cpu.batch_size, 4);
  EXPECT_EQ((cpu.coords.select(1, 0) == 2).sum().item<int64_t>(), 0);
  EXPECT_GT((cpu.coords.select(1, 0) == 3).sum().item<int64_t>(), 0);
}

TEST(Pillars, ThreadCountDoesNotChangeTheResult) {
  auto config = small_lidar_config(4, 300);
  Pillariser pillariser(config);
  auto points = random_cloud(config, 50000, 11);
  int threads = at::get_num_threads();
  at::set_num_threads(1);
  auto one = pillariser.run_cpu(points);
  at::set_num_threads(std::max(2, threads));
  auto many = pillariser.run_cpu(points);
  at::set_num_threads(threads);
  expect_same_pillars(one, many, 0.0);
}

TEST(Pillars, ReusedBuffersNeverOverwriteAHeldResult) {
  auto config = small_lidar_config(4, 300);
  Pillariser pillariser(config);
  auto a = random_cloud(config, 4000, 21), b = random_cloud(config, 4000, 22), c = random_cloud(config, 4000, 23);
  auto held_a = pillariser.run_cpu(a);
  auto held_b = pillariser.run_cpu(b);
  auto held_c = pillariser.run_cpu(c);  // both pool buffers are held: a fresh one
  expect_same_pillars(held_a, pillarise_reference(pillariser.grid(), a));
  expect_same_pillars(held_b, pillarise_reference(pillariser.grid(), b));
  held_a = Pillars{};  // released: its buffer is reused
  expect_same_pillars(pillariser.run_cpu(c), held_c, 0.0);
  expect_same_pillars(held_b, pillarise_reference(pillariser.grid(), b));
  // Reshaping a result in place, then dropping it, leaves the pool's buffers
  // alone, also for the first results, whose buffers were created for them.
  Pillariser fresh(config);
  for (int round = 0; round < 3; ++round) {
    auto reshaped = fresh.run_cpu(a);
    reshaped.num_points.unsqueeze_(1);
    reshaped.coords.unsqueeze_(0);
    reshaped.features.unsqueeze_(0);
  }
  expect_same_pillars(fresh.run_cpu(a), pillarise_reference(fresh.grid(), a));
}

TEST(Pillars, CellBordersAreHalfOpen) {
  Pillariser pillariser(small_lidar_config());
  // x_min, y_min and z_min are inside; x_max, y_max and z_max are outside;
  // a point exactly on an inner border belongs to the cell above it.
  auto points = cloud({{-8.0f, -4.0f, -2.0f, 0, 0},
                       {0.25f, 0.5f, 0, 0, 0},
                       {7.9f, 3.9f, 1.99f, 0, 0},
                       {8.0f, 0, 0, 0, 0},
                       {0, 4.0f, 0, 0, 0},
                       {0, 0, 2.0f, 0, 0},
                       {-8.001f, 0, 0, 0, 0}});
  auto p = pillariser.run_cpu(points);
  EXPECT_EQ(p.stats.out_of_range, 4);
  ASSERT_EQ(p.coords.size(0), 3);
  // (b, iy, ix) order: cell (0, 0) first, then (18, 33), then (31, 63).
  auto expected = torch::tensor({0, 0, 0, 0, 18, 33, 0, 31, 63}, torch::kInt64).view({3, 3});
  EXPECT_TRUE(torch::equal(p.coords, expected)) << p.coords;
  expect_same_pillars(pillariser.run_tensor(points), p);
}

TEST(Pillars, NonFinitePointsAreDroppedAndCounted) {
  Pillariser pillariser(small_lidar_config());
  float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  auto points = cloud({{1, 1, 0, nan, 0}, {1, 1, 0, 0, inf}, {-inf, 1, 0, 0, 0}, {1.1f, 1.1f, 0, 0.5f, 0.1f}});
  auto p = pillariser.run_cpu(points);
  EXPECT_EQ(p.stats.non_finite, 3);
  EXPECT_EQ(p.stats.points_kept(), 1);
  ASSERT_EQ(p.num_points.size(0), 1);
  EXPECT_EQ(p.num_points[0].item<int64_t>(), 1);
  EXPECT_TRUE(torch::isfinite(p.features).all().item<bool>());
  expect_same_pillars(pillariser.run_tensor(points), p);
}

TEST(Pillars, DecorationIsOpenPcdetsPlusTimeLag) {
  Pillariser pillariser(small_lidar_config());
  // Two points in cell (iy 16, ix 32), centre (0.125, 0.125, 0).
  auto points = cloud({{0.0f, 0.0f, 1.0f, 0.5f, 0.1f}, {0.2f, 0.1f, -1.0f, 0.25f, 0.3f}});
  auto p = pillariser.run_cpu(points);
  ASSERT_EQ(p.features.size(0), 1);
  auto expected = torch::tensor({{0.0f, 0.0f, 1.0f, 0.5f, 0.1f, -0.1f, -0.05f, 1.0f, -0.125f, -0.125f, 1.0f},
                                 {0.2f, 0.1f, -1.0f, 0.25f, 0.3f, 0.1f, 0.05f, -1.0f, 0.075f, -0.025f, -1.0f}});
  EXPECT_TRUE(torch::allclose(p.features[0].slice(0, 0, 2), expected, 1e-6, 1e-6)) << p.features[0];
  EXPECT_TRUE(torch::equal(p.features[0].slice(0, 2), torch::zeros({2, 11})));
}

TEST(Pillars, FirstPointsInInputOrderSurvivePointCap) {
  Pillariser pillariser(small_lidar_config(3, 300));
  auto points = torch::zeros({6, 5});
  for (int i = 0; i < 6; ++i) points[i][3] = static_cast<float>(i);  // intensity = arrival order
  auto p = pillariser.run_cpu(points);
  EXPECT_EQ(p.stats.over_point_cap, 3);
  EXPECT_TRUE(torch::equal(p.features[0].select(1, 3), torch::tensor({0.0f, 1.0f, 2.0f})));
  expect_same_pillars(pillariser.run_tensor(points), p);
}

TEST(Pillars, NearestPillarsSurvivePillarCap) {
  Pillariser pillariser(small_lidar_config(4, 2));
  // Three pillars at 1 m, 3 m and 5 m from the origin, listed far first.
  auto points = cloud({{5.1f, 0.1f, 0, 0, 0}, {5.1f, 0.1f, 0, 0, 0}, {3.1f, 0.1f, 0, 0, 0}, {-1.1f, 0.1f, 0, 0, 0}});
  auto p = pillariser.run_cpu(points);
  EXPECT_EQ(p.stats.pillars_dropped, 1);
  EXPECT_EQ(p.stats.in_dropped_pillars, 2);
  ASSERT_EQ(p.coords.size(0), 2);
  EXPECT_EQ(p.coords[0][2].item<int64_t>(), 27);  // x = -1.1
  EXPECT_EQ(p.coords[1][2].item<int64_t>(), 44);  // x = 3.1
  expect_same_pillars(pillariser.run_tensor(points), p);
}

TEST(Pillars, EmptyAndAllInvalidClouds) {
  Pillariser pillariser(small_lidar_config());
  for (const auto& points : {torch::zeros({0, 5}), cloud({{100, 0, 0, 0, 0}})}) {
    auto cpu = pillariser.run_cpu(points);
    EXPECT_EQ(cpu.features.sizes(), (std::vector<int64_t>{0, 4, 11}));
    expect_same_pillars(pillariser.run_tensor(points), cpu);
  }
}

TEST(Pillars, BadInputIsRejectedWithOneLine) {
  Pillariser pillariser(small_lidar_config());
  using sensvla::testing::error_of;
  EXPECT_NE(error_of([&] { pillariser.run_cpu(torch::zeros({4, 4})); }).find("expected a [N, 5] tensor"),
            std::string::npos);
  EXPECT_NE(error_of([&] { pillariser.run_cpu(torch::zeros({4, 5}, torch::kFloat64)); }).find("expected float32"),
            std::string::npos);
  auto bad_batch = torch::tensor({0, 1, 2, 5}, torch::kInt64);
  EXPECT_NE(error_of([&] { pillariser.run_tensor(torch::zeros({4, 5}), bad_batch, 3); }).find("found 5"),
            std::string::npos);
  EXPECT_NE(error_of([&] { pillariser.run_cpu(torch::zeros({4, 5}), {}, 2); }).find("required"), std::string::npos);
}

}  // namespace
}  // namespace sensvla::lidar
