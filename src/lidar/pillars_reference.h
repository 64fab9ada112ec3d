// The naive pillarisation reference: one point at a time, a std::map from
// cell to its points, the max_pillars cap by sorting the non-empty cells by
// distance, decoration accumulated in double. Slow and obviously correct;
// kept beside the fast paths of pillars.h, which are tested (and
// benchmarked) against it.
#pragma once

#include <torch/types.h>

#include "lidar/pillars.h"

namespace sensvla::lidar {

// Same contract as Pillariser::run_cpu (CPU tensors only).
Pillars pillarise_reference(const PillarGrid& grid, const torch::Tensor& points, const torch::Tensor& batch_index = {},
                            int64_t batch_size = 1);

}  // namespace sensvla::lidar
