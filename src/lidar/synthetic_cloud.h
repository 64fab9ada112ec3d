// A deterministic synthetic lidar cloud for benchmarks and tests: what the
// fused front + rear sweep window of a wheel loader roughly looks like in
// the lidar_front frame. Ground returns whose density falls with range,
// a few vertical walls, conical material piles, 1 % of points beyond the
// grid, a few NaN returns; intensity in [0, 1), time lag in [0, 0.5) s.
// Not a simulator: only the statistics that drive pillarisation cost
// (points per pillar, non-empty pillars, invalid points) are meant to be
// plausible.
#pragma once

#include <torch/types.h>

#include <cstdint>

#include "core/config.h"

namespace sensvla::lidar {

// -> [n, 5] float32 (x, y, z, intensity, time_lag), the same for the same seed.
torch::Tensor synthetic_cloud(const LidarConfig& grid, int64_t n, uint64_t seed);

}  // namespace sensvla::lidar
