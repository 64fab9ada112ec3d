// Pillarisation: a lidar cloud in the lidar_front frame -> PointPillars
// pillars with OpenPCDet's decoration plus the time-lag channel.
//
// Three implementations of one definition (docs/lidar.md, "Pillarisation"):
//   - Pillariser::run_cpu: dense cell index, parallel over points, scratch
//     buffers reused across calls (no per-point allocation);
//   - Pillariser::run_tensor: torch tensor ops only (sort, unique, scatter),
//     so it runs wherever the points live, CUDA included;
//   - pillarise_reference (pillars_reference.h): a naive per-point loop,
//     the algorithmic reference both are tested against.
//
// Definition, in brief: a point is kept when all five values are finite,
// z_min <= z < z_max, and its cell ix = floor((x - x_min) / pillar_size)
// (float32 arithmetic), iy likewise, lies in [0, nx) x [0, ny) (half-open
// cells). Within a pillar the first max_points_per_pillar points in input
// order survive. When a cloud has more than max_pillars non-empty pillars,
// the ones whose cell centre is nearest the lidar_front origin survive (ties
// by row-major cell index). The policy uses no randomness, so the result is
// the same for every seed and a cached BEV map stays valid.
//
// Legend: N points, P pillars (kept, all samples together), M max points per
// pillar, F = 11 decorated features, b sample index in the batch.
#pragma once

#include <torch/types.h>

#include <cstdint>
#include <vector>

#include "core/config.h"

namespace sensvla::lidar {

constexpr int64_t kPointDims = 5;  // x, y, z, intensity, time_lag
// x, y, z, intensity, time_lag, (x, y, z) - pillar mean, (x, y, z) - cell centre.
constexpr int64_t kPillarFeatures = 11;

// The pillar grid in float32, exactly as every implementation computes it.
struct PillarGrid {
  float x_min = 0, y_min = 0, z_min = 0, z_max = 0;
  float pillar_size = 0;
  int64_t nx = 0, ny = 0;
  int64_t max_points = 0;   // per pillar (M)
  int64_t max_pillars = 0;  // per sample

  static PillarGrid from_config(const LidarConfig& config);
  int64_t cells() const { return nx * ny; }
  float centre_x(int64_t ix) const;  // cell centres as the decoration uses them
  float centre_y(int64_t iy) const;
  float centre_z() const;
};

// Why points were not placed in a pillar, summed over the batch.
struct PillarStats {
  int64_t points_in = 0;
  int64_t non_finite = 0;         // any of the 5 values NaN or +-inf
  int64_t out_of_range = 0;       // finite but outside the grid or z range
  int64_t over_point_cap = 0;     // beyond max_points_per_pillar in a kept pillar
  int64_t in_dropped_pillars = 0; // every point of a pillar beyond max_pillars
  int64_t pillars_dropped = 0;
  int64_t points_kept() const {
    return points_in - non_finite - out_of_range - over_point_cap - in_dropped_pillars;
  }
  bool operator==(const PillarStats& o) const;
};

// Pillars of a batch, ordered by (b, iy, ix).
struct Pillars {
  torch::Tensor features;    // [P, M, F] float32; padded rows are all zero
  torch::Tensor num_points;  // [P] int64, 1..M
  torch::Tensor coords;      // [P, 3] int64: (b, iy, ix)
  int64_t batch_size = 0;
  PillarStats stats;
};

// Shape and value checks of a cloud (one line, naming `what`): points
// [N, 5] float32; batch_index [N] int64 in [0, batch_size) or undefined
// (then every point belongs to sample 0 and batch_size must be 1).
void check_cloud(const torch::Tensor& points, const torch::Tensor& batch_index, int64_t batch_size,
                 const std::string& what);

class Pillariser {
 public:
  explicit Pillariser(const LidarConfig& config);
  const PillarGrid& grid() const { return grid_; }

  // CPU fast path. points [N, 5] float32 on the CPU (any strides);
  // batch_index [N] int64 or undefined. Uses at::get_num_threads() threads.
  Pillars run_cpu(const torch::Tensor& points, const torch::Tensor& batch_index = {}, int64_t batch_size = 1);

  // Tensor-op path on points.device(); same result as run_cpu.
  Pillars run_tensor(const torch::Tensor& points, const torch::Tensor& batch_index = {},
                     int64_t batch_size = 1) const;

  // run_cpu for CPU points, run_tensor otherwise.
  Pillars run(const torch::Tensor& points, const torch::Tensor& batch_index = {}, int64_t batch_size = 1);

  // [cells] int64: survival rank of each cell under the max_pillars cap
  // (0 = nearest the origin), the order both fast paths select by.
  const torch::Tensor& cell_rank() const { return cell_rank_; }

 private:
  void select_pillars(int64_t batch_size, PillarStats& stats);

  PillarGrid grid_;
  torch::Tensor cell_rank_;           // [cells] int64
  std::vector<int32_t> cells_by_rank_;  // cell indices, nearest first
  // Scratch reused across run_cpu calls.
  std::vector<int32_t> key_;      // [N] b * cells + cell, or -1 (non-finite), -2 (out of range)
  std::vector<int32_t> slot_;     // [N] order of the point within its cell
  std::vector<int32_t> count_;    // [batch * cells] points per cell
  std::vector<int32_t> pillar_;   // [batch * cells] output pillar index, -1 for none
  std::vector<int64_t> nonempty_; // [batch] non-empty cells per sample
  // Up to two buffers per output, reused once no result refers to them: a
  // fresh 26 MB feature tensor per call (sensvla-2b) costs more in page
  // faults than the pillarisation itself, and so do coords and num_points.
  std::vector<torch::Tensor> feature_pool_, coords_pool_, num_pool_;
};

// The decoration, from raw points by tensor ops. raw [P, M, 5] (padded rows
// zero), num_points [P], coords [P, 3] -> [P, M, F] with padded rows zero.
torch::Tensor decorate(const torch::Tensor& raw, const torch::Tensor& num_points, const torch::Tensor& coords,
                       const PillarGrid& grid);

}  // namespace sensvla::lidar
