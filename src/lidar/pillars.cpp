// The two fast pillarisation paths (see pillars.h for the definition they
// share) and the tensor-op decoration.
//
// CPU path, in passes over reused scratch arrays:
//   1. parallel over points: cell key b * cells + iy * nx + ix, or a drop code;
//   2. sequential over points: per-cell count; a point's order within its cell
//      is the count before it (this pass is what keeps "first M in input order"
//      exact; it is one increment per point);
//   3. per sample: the pillars that survive max_pillars (walk cells nearest
//      first) and their output index in (b, iy, ix) order;
//   4. parallel over points: copy each surviving point to its row;
//   5. parallel over pillars: decoration in place, padded rows zeroed.
#include "lidar/pillars.h"

#include <ATen/Parallel.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <numeric>

#include "core/error.h"

#ifdef __linux__
#include <sys/mman.h>
#endif

namespace sensvla::lidar {
namespace {

constexpr int32_t kNonFinite = -1;
constexpr int32_t kOutOfRange = -2;

// Cell of one point in the float32 arithmetic every path uses, or a drop code.
// Branch-free: v = (x - x_min) / size is inside [0, nx) exactly when
// floor(v) is, and then floor(v) equals the truncation (int)v, so the same
// cells as the definition come out without a floor. NaN fails every
// comparison; the finiteness test comes first so NaN counts as non-finite.
inline int32_t cell_key(const float* p, int32_t sample_base, const PillarGrid& g) {
  uint32_t bad = 0;
  for (int d = 0; d < kPointDims; ++d) {
    uint32_t bits;
    std::memcpy(&bits, p + d, sizeof bits);
    bad |= static_cast<uint32_t>((bits & 0x7f800000u) == 0x7f800000u);  // exponent all ones: inf or NaN
  }
  float vx = (p[0] - g.x_min) / g.pillar_size;
  float vy = (p[1] - g.y_min) / g.pillar_size;
  bool inside = (vx >= 0.0f) & (vx < static_cast<float>(g.nx)) & (vy >= 0.0f) & (vy < static_cast<float>(g.ny)) &
                (p[2] >= g.z_min) & (p[2] < g.z_max);
  int32_t ix = static_cast<int32_t>(inside ? vx : 0.0f), iy = static_cast<int32_t>(inside ? vy : 0.0f);
  int32_t key = inside ? sample_base + iy * static_cast<int32_t>(g.nx) + ix : kOutOfRange;
  return bad ? kNonFinite : key;
}

// Decorates one pillar in place: rows [0, n) hold raw points in columns 0..4.
void decorate_pillar(float* rows, int64_t n, int64_t iy, int64_t ix, const PillarGrid& g) {
  float sum[3] = {0, 0, 0};
  for (int64_t j = 0; j < n; ++j) {
    for (int d = 0; d < 3; ++d) sum[d] += rows[j * kPillarFeatures + d];
  }
  float count = static_cast<float>(n);
  float mean[3] = {sum[0] / count, sum[1] / count, sum[2] / count};
  float centre[3] = {g.centre_x(ix), g.centre_y(iy), g.centre_z()};
  for (int64_t j = 0; j < n; ++j) {
    float* r = rows + j * kPillarFeatures;
    for (int d = 0; d < 3; ++d) {
      r[5 + d] = r[d] - mean[d];
      r[8 + d] = r[d] - centre[d];
    }
  }
  std::memset(rows + n * kPillarFeatures, 0, sizeof(float) * (g.max_points - n) * kPillarFeatures);
}

}  // namespace

PillarGrid PillarGrid::from_config(const LidarConfig& c) {
  PillarGrid g;
  g.x_min = static_cast<float>(c.x_min);
  g.y_min = static_cast<float>(c.y_min);
  g.z_min = static_cast<float>(c.z_min);
  g.z_max = static_cast<float>(c.z_max);
  g.pillar_size = static_cast<float>(c.pillar_size);
  g.nx = c.grid_x();
  g.ny = c.grid_y();
  g.max_points = c.max_points_per_pillar;
  g.max_pillars = c.max_pillars;
  return g;
}

float PillarGrid::centre_x(int64_t ix) const { return (static_cast<float>(ix) + 0.5f) * pillar_size + x_min; }
float PillarGrid::centre_y(int64_t iy) const { return (static_cast<float>(iy) + 0.5f) * pillar_size + y_min; }
// OpenPCDet's z offset: the pillar spans the whole z range.
float PillarGrid::centre_z() const { return 0.5f * (z_max - z_min) + z_min; }

bool PillarStats::operator==(const PillarStats& o) const {
  return points_in == o.points_in && non_finite == o.non_finite && out_of_range == o.out_of_range &&
         over_point_cap == o.over_point_cap && in_dropped_pillars == o.in_dropped_pillars &&
         pillars_dropped == o.pillars_dropped;
}

void check_cloud(const torch::Tensor& points, const torch::Tensor& batch_index, int64_t batch_size,
                 const std::string& what) {
  if (!points.defined() || points.dim() != 2 || points.size(1) != kPointDims) {
    throw_bad_input(what + ": points: expected a [N, 5] tensor (x, y, z, intensity, time_lag), got " +
                    (points.defined() ? c10::str(points.sizes()) : std::string("none")));
  }
  if (points.scalar_type() != torch::kFloat32) {
    throw_bad_input(what + ": points: expected float32, got " + std::string(c10::toString(points.scalar_type())));
  }
  if (batch_size < 1) throw_bad_input(what + ": batch_size: expected >= 1, got " + std::to_string(batch_size));
  if (!batch_index.defined()) {
    if (batch_size != 1) throw_bad_input(what + ": batch_index: required when batch_size > 1");
    return;
  }
  if (batch_index.dim() != 1 || batch_index.size(0) != points.size(0) || batch_index.scalar_type() != torch::kInt64) {
    throw_bad_input(what + ": batch_index: expected [" + std::to_string(points.size(0)) + "] int64, got " +
                    c10::str(batch_index.sizes()) + " " + c10::toString(batch_index.scalar_type()));
  }
  if (batch_index.device() != points.device()) throw_bad_input(what + ": batch_index: not on the points' device");
  if (batch_index.numel() > 0) {
    auto range = torch::stack({batch_index.min(), batch_index.max()}).cpu();
    int64_t lo = range[0].item<int64_t>(), hi = range[1].item<int64_t>();
    if (lo < 0 || hi >= batch_size) {
      throw_bad_input(what + ": batch_index: expected values in [0, " + std::to_string(batch_size) + "), found " +
                      std::to_string(lo < 0 ? lo : hi));
    }
  }
}

Pillariser::Pillariser(const LidarConfig& config) : grid_(PillarGrid::from_config(config)) {
  config.validate();
  int64_t cells = grid_.cells();
  std::vector<double> dist(cells);
  for (int64_t c = 0; c < cells; ++c) {
    double cx = grid_.centre_x(c % grid_.nx), cy = grid_.centre_y(c / grid_.nx);
    dist[c] = cx * cx + cy * cy;
  }
  cells_by_rank_.resize(cells);
  std::iota(cells_by_rank_.begin(), cells_by_rank_.end(), 0);
  std::sort(cells_by_rank_.begin(), cells_by_rank_.end(),
            [&](int32_t a, int32_t b) { return dist[a] != dist[b] ? dist[a] < dist[b] : a < b; });
  cell_rank_ = torch::empty({cells}, torch::kInt64);
  auto* rank = cell_rank_.data_ptr<int64_t>();
  for (int64_t r = 0; r < cells; ++r) rank[cells_by_rank_[r]] = r;
}

// Marks the surviving cells of each sample in pillar_ (0 = keep, -1 = not).
void Pillariser::select_pillars(int64_t batch_size, PillarStats& stats) {
  int64_t cells = grid_.cells();
  pillar_.assign(batch_size * cells, -1);
  for (int64_t b = 0; b < batch_size; ++b) {
    const int32_t* count = count_.data() + b * cells;
    int32_t* keep = pillar_.data() + b * cells;
    if (nonempty_[b] <= grid_.max_pillars) {
      for (int64_t c = 0; c < cells; ++c) keep[c] = count[c] > 0 ? 0 : -1;
      continue;
    }
    stats.pillars_dropped += nonempty_[b] - grid_.max_pillars;
    int64_t taken = 0;
    for (int64_t r = 0; r < cells && taken < grid_.max_pillars; ++r) {
      int32_t c = cells_by_rank_[r];
      if (count[c] > 0) {
        keep[c] = 0;
        ++taken;
      }
    }
  }
}

namespace {

// A CPU tensor of `numel` elements for an output pool. Buffers of 2 MiB and
// more are 2 MiB aligned and advised for transparent huge pages: the copy
// pass writes rows scattered over the whole feature buffer, and with 4 KiB
// pages nearly every write also misses the TLB (a nested page walk in a VM).
torch::Tensor pool_tensor(int64_t numel, torch::ScalarType dtype) {
  constexpr size_t kHuge = size_t{2} << 20;
  size_t bytes = static_cast<size_t>(numel) * c10::elementSize(dtype);
#ifdef __linux__
  if (bytes >= kHuge) {
    size_t rounded = (bytes + kHuge - 1) / kHuge * kHuge;
    void* data = std::aligned_alloc(kHuge, rounded);
    if (data != nullptr) {
      madvise(data, rounded, MADV_HUGEPAGE);  // advice only: without THP the buffer still works
      return torch::from_blob(data, {numel}, [](void* ptr) { std::free(ptr); }, torch::TensorOptions(dtype));
    }
  }
#endif
  return torch::empty({numel}, dtype);
}

// `numel` elements from `pool` that no earlier result still uses: at most two
// buffers per pool, reused once the caller dropped the result that held one.
// Results are always views with a TensorImpl of their own (returning a new
// pool entry itself once let a held result be overwritten: its storage use
// count was 1), so holding one shows in the storage's use count and
// reshaping one in place cannot reshape the pool's buffer.
torch::Tensor pooled(std::vector<torch::Tensor>& pool, int64_t numel, torch::ScalarType dtype) {
  for (auto& buffer : pool) {
    if (buffer.storage().use_count() != 1) continue;  // a returned Pillars still holds it
    if (buffer.numel() < numel) buffer = pool_tensor(numel, dtype);
    return buffer.slice(0, 0, numel).view({numel});
  }
  auto fresh = pool_tensor(numel, dtype);
  if (pool.size() < 2) pool.push_back(fresh);
  return fresh.view({numel});
}

}  // namespace

Pillars Pillariser::run_cpu(const torch::Tensor& points, const torch::Tensor& batch_index, int64_t batch_size) {
  check_cloud(points, batch_index, batch_size, "pillarise (cpu)");
  if (!points.device().is_cpu()) throw_bad_input("pillarise (cpu): points: expected a CPU tensor");
  const int64_t cells = grid_.cells(), n = points.size(0), m = grid_.max_points;
  if (batch_size * cells > std::numeric_limits<int32_t>::max()) {
    throw_bad_input("pillarise (cpu): batch_size: " + std::to_string(batch_size) + " samples of " +
                    std::to_string(cells) + " cells exceed the 32-bit cell index");
  }
  auto pts = points.contiguous();
  auto bidx = batch_index.defined() ? batch_index.contiguous() : batch_index;
  const float* p = pts.data_ptr<float>();
  const int64_t* bi = bidx.defined() ? bidx.data_ptr<int64_t>() : nullptr;
  Pillars out;
  out.batch_size = batch_size;
  out.stats.points_in = n;

  key_.resize(n);
  slot_.resize(n);
  at::parallel_for(0, n, 8192, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      key_[i] = cell_key(p + i * kPointDims, static_cast<int32_t>((bi ? bi[i] : 0) * cells), grid_);
    }
  });
  count_.assign(batch_size * cells, 0);
  nonempty_.assign(batch_size, 0);
  for (int64_t i = 0; i < n; ++i) {
    int32_t k = key_[i];
    if (k < 0) {
      ++(k == kNonFinite ? out.stats.non_finite : out.stats.out_of_range);
      continue;
    }
    int32_t r = count_[k]++;
    slot_[i] = r;
    if (r == 0) ++nonempty_[bi ? bi[i] : 0];
  }
  select_pillars(batch_size, out.stats);

  // Output index of each surviving cell, in (b, iy, ix) order.
  int64_t total = 0;
  for (int64_t b = 0; b < batch_size; ++b) total += std::min<int64_t>(nonempty_[b], grid_.max_pillars);
  out.coords = pooled(coords_pool_, total * 3, torch::kInt64).view({total, 3});
  out.num_points = pooled(num_pool_, total, torch::kInt64);
  int64_t* coords = out.coords.data_ptr<int64_t>();
  int64_t* num = out.num_points.data_ptr<int64_t>();
  int64_t next = 0;
  for (int64_t b = 0, k = 0; b < batch_size; ++b) {
    for (int64_t iy = 0; iy < grid_.ny; ++iy) {
      for (int64_t ix = 0; ix < grid_.nx; ++ix, ++k) {
        if (count_[k] == 0) continue;
        if (pillar_[k] < 0) {
          out.stats.in_dropped_pillars += count_[k];
          continue;
        }
        pillar_[k] = static_cast<int32_t>(next);
        coords[3 * next] = b;
        coords[3 * next + 1] = iy;
        coords[3 * next + 2] = ix;
        num[next] = std::min<int64_t>(count_[k], m);
        out.stats.over_point_cap += std::max<int64_t>(0, count_[k] - m);
        ++next;
      }
    }
  }

  if (total * m > std::numeric_limits<int32_t>::max()) {
    throw_bad_input("pillarise (cpu): " + std::to_string(total) + " pillars of " + std::to_string(m) +
                    " points exceed the 32-bit row index");
  }
  out.features = pooled(feature_pool_, total * m * kPillarFeatures, torch::kFloat32).view({total, m, kPillarFeatures});
  float* feat = out.features.data_ptr<float>();
  at::parallel_for(0, n, 8192, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      int32_t k = key_[i];
      if (k < 0 || pillar_[k] < 0 || slot_[i] >= m) continue;
      std::memcpy(feat + (static_cast<int64_t>(pillar_[k]) * m + slot_[i]) * kPillarFeatures, p + i * kPointDims,
                  sizeof(float) * kPointDims);
    }
  });
  at::parallel_for(0, total, 256, [&](int64_t begin, int64_t end) {
    for (int64_t q = begin; q < end; ++q) {
      decorate_pillar(feat + q * m * kPillarFeatures, num[q], coords[3 * q + 1], coords[3 * q + 2], grid_);
    }
  });
  return out;
}

torch::Tensor decorate(const torch::Tensor& raw, const torch::Tensor& num_points, const torch::Tensor& coords,
                       const PillarGrid& grid) {
  TORCH_CHECK(raw.dim() == 3 && raw.size(2) == kPointDims, "decorate: raw must be [P, M, 5]");
  auto fopt = raw.options();
  auto mask = torch::arange(raw.size(1), num_points.options()).unsqueeze(0) < num_points.unsqueeze(1);  // [P, M]
  auto xyz = raw.slice(2, 0, 3);
  auto mean = xyz.sum(1, /*keepdim=*/true) / num_points.to(fopt).view({-1, 1, 1});  // [P, 1, 3]
  auto half = torch::full({}, 0.5f, fopt), size = torch::full({}, grid.pillar_size, fopt);
  auto cx = (coords.select(1, 2).to(fopt) + half) * size + torch::full({}, grid.x_min, fopt);
  auto cy = (coords.select(1, 1).to(fopt) + half) * size + torch::full({}, grid.y_min, fopt);
  auto cz = torch::full_like(cx, grid.centre_z());
  auto centre = torch::stack({cx, cy, cz}, 1).unsqueeze(1);  // [P, 1, 3]
  auto features = torch::cat({raw, xyz - mean, xyz - centre}, 2);
  return features * mask.unsqueeze(2).to(fopt);
}

}  // namespace sensvla::lidar
