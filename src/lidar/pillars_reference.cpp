// Naive pillarisation (see pillars_reference.h). Written from the definition
// in pillars.h without sharing code with the fast paths beyond the grid's
// cell-centre formula.
#include "lidar/pillars_reference.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <vector>

#include "core/error.h"

namespace sensvla::lidar {
namespace {

using CellKey = std::tuple<int64_t, int64_t, int64_t>;  // (b, iy, ix): the output order

// The cells of one sample that survive max_pillars: nearest centre first.
std::vector<CellKey> surviving(const std::vector<CellKey>& cells, const PillarGrid& g) {
  if (static_cast<int64_t>(cells.size()) <= g.max_pillars) return cells;
  auto distance = [&](const CellKey& c) {
    double x = g.centre_x(std::get<2>(c)), y = g.centre_y(std::get<1>(c));
    return x * x + y * y;
  };
  std::vector<CellKey> sorted = cells;
  std::sort(sorted.begin(), sorted.end(), [&](const CellKey& a, const CellKey& b) {
    double da = distance(a), db = distance(b);
    if (da != db) return da < db;
    return std::get<1>(a) * g.nx + std::get<2>(a) < std::get<1>(b) * g.nx + std::get<2>(b);
  });
  sorted.resize(g.max_pillars);
  std::sort(sorted.begin(), sorted.end());
  return sorted;
}

void write_pillar(float* rows, const std::vector<const float*>& members, int64_t iy, int64_t ix,
                  const PillarGrid& g) {
  double mean[3] = {0, 0, 0};
  for (const float* p : members) {
    for (int d = 0; d < 3; ++d) mean[d] += p[d];
  }
  for (double& v : mean) v /= static_cast<double>(members.size());
  double centre[3] = {g.centre_x(ix), g.centre_y(iy), g.centre_z()};
  for (size_t j = 0; j < members.size(); ++j) {
    float* r = rows + j * kPillarFeatures;
    for (int d = 0; d < kPointDims; ++d) r[d] = members[j][d];
    for (int d = 0; d < 3; ++d) {
      r[5 + d] = static_cast<float>(members[j][d] - mean[d]);
      r[8 + d] = static_cast<float>(members[j][d] - centre[d]);
    }
  }
}

}  // namespace

Pillars pillarise_reference(const PillarGrid& g, const torch::Tensor& points, const torch::Tensor& batch_index,
                            int64_t batch_size) {
  check_cloud(points, batch_index, batch_size, "pillarise (reference)");
  auto pts = points.contiguous();
  Pillars out;
  out.batch_size = batch_size;
  out.stats.points_in = pts.size(0);
  std::map<CellKey, std::vector<const float*>> members;  // every point, in input order
  for (int64_t i = 0; i < pts.size(0); ++i) {
    const float* p = pts.data_ptr<float>() + i * kPointDims;
    if (!std::all_of(p, p + kPointDims, [](float v) { return std::isfinite(v); })) {
      ++out.stats.non_finite;
      continue;
    }
    float cx = std::floor((p[0] - g.x_min) / g.pillar_size);
    float cy = std::floor((p[1] - g.y_min) / g.pillar_size);
    if (cx < 0 || cx >= g.nx || cy < 0 || cy >= g.ny || !(p[2] >= g.z_min) || !(p[2] < g.z_max)) {
      ++out.stats.out_of_range;
      continue;
    }
    int64_t b = batch_index.defined() ? batch_index[i].item<int64_t>() : 0;
    members[{b, static_cast<int64_t>(cy), static_cast<int64_t>(cx)}].push_back(p);
  }
  std::vector<CellKey> kept;
  for (int64_t b = 0; b < batch_size; ++b) {
    std::vector<CellKey> cells;
    for (const auto& [key, list] : members) {
      if (std::get<0>(key) == b) cells.push_back(key);
    }
    auto survivors = surviving(cells, g);
    out.stats.pillars_dropped += static_cast<int64_t>(cells.size() - survivors.size());
    kept.insert(kept.end(), survivors.begin(), survivors.end());
  }
  const int64_t p = static_cast<int64_t>(kept.size());
  out.features = torch::zeros({p, g.max_points, kPillarFeatures});
  out.num_points = torch::zeros({p}, torch::kInt64);
  out.coords = torch::zeros({p, 3}, torch::kInt64);
  std::map<CellKey, bool> is_kept;
  for (const auto& key : kept) is_kept[key] = true;
  for (const auto& [key, list] : members) {
    if (!is_kept.count(key)) out.stats.in_dropped_pillars += static_cast<int64_t>(list.size());
  }
  for (int64_t q = 0; q < p; ++q) {
    auto [b, iy, ix] = kept[q];
    std::vector<const float*> list = members[kept[q]];
    if (static_cast<int64_t>(list.size()) > g.max_points) {
      out.stats.over_point_cap += static_cast<int64_t>(list.size()) - g.max_points;
      list.resize(g.max_points);
    }
    out.coords[q][0] = b;
    out.coords[q][1] = iy;
    out.coords[q][2] = ix;
    out.num_points[q] = static_cast<int64_t>(list.size());
    write_pillar(out.features[q].data_ptr<float>(), list, iy, ix, g);
  }
  return out;
}

}  // namespace sensvla::lidar
