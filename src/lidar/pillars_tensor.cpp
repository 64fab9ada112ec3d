// The tensor-op pillarisation path: the definition of pillars.h written as
// whole-tensor operations (masks, a stable sort by cell key, run-length
// grouping, scatter) so it runs on whatever device holds the points, with no
// per-point host loop. The only host synchronisations are the sizes that
// nonzero() needs and one copy of the statistics at the end.
#include <torch/torch.h>

#include "core/error.h"
#include "lidar/pillars.h"

namespace sensvla::lidar {
namespace {

// Points that pass the finite, z and grid tests, with their cell keys.
struct ValidPoints {
  torch::Tensor index;  // [V] int64 rows of `points`
  torch::Tensor key;    // [V] int64 b * cells + iy * nx + ix
  torch::Tensor finite_count;  // [] int64
};

ValidPoints valid_points(const torch::Tensor& points, const torch::Tensor& batch_index, const PillarGrid& g) {
  auto fopt = points.options();
  // Divisors as device tensors: CUDA turns division by a host scalar into a
  // multiplication by its reciprocal, which moves points on cell borders.
  auto size = torch::full({}, g.pillar_size, fopt);
  auto fx = torch::floor((points.select(1, 0) - torch::full({}, g.x_min, fopt)) / size);
  auto fy = torch::floor((points.select(1, 1) - torch::full({}, g.y_min, fopt)) / size);
  auto z = points.select(1, 2);
  auto finite = torch::isfinite(points).all(1);
  auto inside = finite & (fx >= 0) & (fx < static_cast<double>(g.nx)) & (fy >= 0) &
                (fy < static_cast<double>(g.ny)) & (z >= torch::full({}, g.z_min, fopt)) &
                (z < torch::full({}, g.z_max, fopt));
  ValidPoints v;
  v.index = inside.nonzero().squeeze(1);
  auto ix = fx.index_select(0, v.index).to(torch::kInt64);
  auto iy = fy.index_select(0, v.index).to(torch::kInt64);
  v.key = iy * g.nx + ix;
  if (batch_index.defined()) v.key = v.key + batch_index.index_select(0, v.index) * g.cells();
  v.finite_count = finite.sum();
  return v;
}

// Keep mask over the distinct cells `keys` (sorted): at most max_pillars per
// sample, nearest the origin first (by `cell_rank`).
torch::Tensor pillar_keep(const torch::Tensor& keys, const torch::Tensor& cell_rank, int64_t batch_size,
                          const PillarGrid& g) {
  auto sample = torch::div(keys, g.cells(), "floor");
  auto cell = keys - sample * g.cells();
  auto priority = sample * g.cells() + cell_rank.index_select(0, cell);
  auto order = torch::argsort(priority);
  auto per_sample = torch::bincount(sample, {}, batch_size);
  auto first = per_sample.cumsum(0) - per_sample;
  auto position = torch::arange(keys.size(0), keys.options()) - first.index_select(0, sample.index_select(0, order));
  auto keep = torch::zeros({keys.size(0)}, keys.options().dtype(torch::kBool));
  keep.index_put_({order}, position < g.max_pillars);
  return keep;
}

Pillars empty_pillars(const torch::Tensor& points, int64_t batch_size, const PillarGrid& g) {
  Pillars out;
  out.batch_size = batch_size;
  out.features = torch::zeros({0, g.max_points, kPillarFeatures}, points.options());
  out.num_points = torch::zeros({0}, points.options().dtype(torch::kInt64));
  out.coords = torch::zeros({0, 3}, points.options().dtype(torch::kInt64));
  return out;
}

}  // namespace

Pillars Pillariser::run_tensor(const torch::Tensor& points, const torch::Tensor& batch_index,
                               int64_t batch_size) const {
  check_cloud(points, batch_index, batch_size, "pillarise (tensor)");
  const PillarGrid& g = grid_;
  ValidPoints valid = valid_points(points, batch_index, g);
  const int64_t n = points.size(0), nv = valid.index.size(0);
  Pillars out = empty_pillars(points, batch_size, g);
  if (nv == 0) {
    out.stats.points_in = n;
    out.stats.non_finite = n - valid.finite_count.item<int64_t>();
    out.stats.out_of_range = n - out.stats.non_finite;
    return out;
  }
  auto lopt = valid.key.options();
  // Stable: equal keys keep input order, so a point's rank in its cell is
  // its order of arrival.
  auto [sorted_key, order] = torch::sort(valid.key, /*stable=*/true, 0, /*descending=*/false);
  auto [cells, inverse, counts] = torch::unique_consecutive(sorted_key, /*return_inverse=*/true,
                                                            /*return_counts=*/true);
  auto start = counts.cumsum(0) - counts;
  auto rank = torch::arange(nv, lopt) - start.index_select(0, inverse);

  auto rank_table = cell_rank_.to(points.device());
  auto keep = pillar_keep(cells, rank_table, batch_size, g);
  auto new_index = keep.to(torch::kInt64).cumsum(0) - 1;
  auto point_keep = keep.index_select(0, inverse) & (rank < g.max_points);
  auto sel = point_keep.nonzero().squeeze(1);

  auto kept_cells = cells.masked_select(keep);
  const int64_t p = kept_cells.size(0);
  auto raw = torch::zeros({p, g.max_points, kPointDims}, points.options());
  auto rows = points.index_select(0, valid.index.index_select(0, order.index_select(0, sel)));
  raw.index_put_({new_index.index_select(0, inverse.index_select(0, sel)), rank.index_select(0, sel)}, rows);

  auto sample = torch::div(kept_cells, g.cells(), "floor");
  auto cell = kept_cells - sample * g.cells();
  out.coords = torch::stack({sample, torch::div(cell, g.nx, "floor"), cell.remainder(g.nx)}, 1);
  auto kept_counts = counts.masked_select(keep);
  out.num_points = kept_counts.clamp_max(g.max_points);
  out.features = decorate(raw, out.num_points, out.coords, g);

  auto dropped = keep.logical_not();
  auto stats = torch::stack({valid.finite_count, (kept_counts - g.max_points).clamp_min(0).sum(),
                             counts.masked_select(dropped).sum(), dropped.sum()})
                   .cpu();
  auto* s = stats.data_ptr<int64_t>();
  out.stats.points_in = n;
  out.stats.non_finite = n - s[0];
  out.stats.out_of_range = s[0] - nv;
  out.stats.over_point_cap = s[1];
  out.stats.in_dropped_pillars = s[2];
  out.stats.pillars_dropped = s[3];
  return out;
}

Pillars Pillariser::run(const torch::Tensor& points, const torch::Tensor& batch_index, int64_t batch_size) {
  if (points.defined() && points.device().is_cpu()) return run_cpu(points, batch_index, batch_size);
  return run_tensor(points, batch_index, batch_size);
}

}  // namespace sensvla::lidar
