// Heightfield ray casting: a walk over the maximum pyramid (skip what the
// ray passes above, descend where it dips below) and an exact quadratic per
// cell; the reference walk is a plain DDA over every cell.
#include "sim/heightfield.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sensvla::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Visits the cells of a grid (unit cells, n_x by n_y) crossed by the 2-D ray
// g + t*dg for t in [t0, t1], in order; stops when visit returns true.
template <class F>
bool dda(double gx, double gy, double dgx, double dgy, double t0, double t1, int n_x, int n_y, F&& visit) {
  const double px = gx + dgx * t0, py = gy + dgy * t0;
  int ix = std::clamp(static_cast<int>(std::floor(px)), 0, n_x - 1);
  int iy = std::clamp(static_cast<int>(std::floor(py)), 0, n_y - 1);
  const int sx = dgx > 0 ? 1 : -1, sy = dgy > 0 ? 1 : -1;
  const double ddx = dgx != 0 ? std::abs(1.0 / dgx) : kInf, ddy = dgy != 0 ? std::abs(1.0 / dgy) : kInf;
  double nx_t = dgx != 0 ? ((dgx > 0 ? ix + 1 - gx : ix - gx) / dgx) : kInf;
  double ny_t = dgy != 0 ? ((dgy > 0 ? iy + 1 - gy : iy - gy) / dgy) : kInf;
  double t = t0;
  while (t < t1) {
    const double tn = std::min({nx_t, ny_t, t1});
    if (visit(ix, iy, t, tn)) return true;
    t = tn;
    if (nx_t <= ny_t) {
      ix += sx, nx_t += ddx;
      if (ix < 0 || ix >= n_x) break;
    } else {
      iy += sy, ny_t += ddy;
      if (iy < 0 || iy >= n_y) break;
    }
  }
  return false;
}

// floor() as an int without the libm call (no SSE4.1 rounding in the
// baseline x86-64 ISA); the grid coordinates it sees are small.
inline int ifloor(double x) {
  const int i = static_cast<int>(x);
  return i - (x < static_cast<double>(i));
}

// Clips [t0, t1] to the slab lo <= o + t d <= hi; false when empty.
bool clip(double o, double d, double lo, double hi, double* t0, double* t1) {
  if (d == 0) return o >= lo && o <= hi;
  double a = (lo - o) / d, b = (hi - o) / d;
  if (a > b) std::swap(a, b);
  *t0 = std::max(*t0, a), *t1 = std::min(*t1, b);
  return *t0 <= *t1;
}

}  // namespace

Heightfield::Heightfield(double x0, double y0, double cell, int nx, int ny, float fill)
    : x0_(x0), y0_(y0), cell_(cell), nx_(nx), ny_(ny), h_(static_cast<size_t>(nx) * ny, fill) {
  if (empty()) return;
  int w = nx_ - 1, h = ny_ - 1;
  size_t total = 0;
  for (levels_ = 0; levels_ < kMaxLevels; ++levels_) {
    w_[levels_] = w, hgt_[levels_] = h, off_[levels_] = total;
    total += static_cast<size_t>(w) * h;
    if (w == 1 && h == 1) break;
    w = (w + 1) / 2, h = (h + 1) / 2;
  }
  ++levels_;
  mip_.assign(total, fill);
  max_ = min_ = fill;
}

void Heightfield::update_tiles() {
  min_ = kInf;
  update_tiles(0, 0, nx_ - 1, ny_ - 1);
}

void Heightfield::update_tiles(int i0, int j0, int i1, int j1) {
  if (empty()) return;
  float lowest = std::numeric_limits<float>::infinity();
  for (int j = std::max(0, j0); j <= std::min(ny_ - 1, j1); ++j)
    for (int i = std::max(0, i0); i <= std::min(nx_ - 1, i1); ++i) lowest = std::min(lowest, at(i, j));
  min_ = std::min(min_, static_cast<double>(lowest));  // stays a lower bound when a part is lowered
  if (!base_.empty()) min_ = -kInf;  // bare cells are holes: reaching the lowest vertex proves nothing
  // Cells touching the vertex box, then their ancestors level by level.
  int a0 = std::max(0, i0 - 1), a1 = std::min(nx_ - 2, i1), b0 = std::max(0, j0 - 1), b1 = std::min(ny_ - 2, j1);
  for (int b = b0; b <= b1; ++b) {
    float* row = &mip_[static_cast<size_t>(b) * w_[0]];
    for (int a = a0; a <= a1; ++a) {
      row[a] = std::max(std::max(at(a, b), at(a + 1, b)), std::max(at(a, b + 1), at(a + 1, b + 1)));
      if (!base_.empty()) {
        const size_t k = static_cast<size_t>(b) * nx_ + a;
        const bool bare = h_[k] <= base_[k] + 1e-3f && h_[k + 1] <= base_[k + 1] + 1e-3f &&
                          h_[k + nx_] <= base_[k + nx_] + 1e-3f && h_[k + nx_ + 1] <= base_[k + nx_ + 1] + 1e-3f;
        if (bare) row[a] = -std::numeric_limits<float>::infinity();
      }
    }
  }
  for (int l = 1; l < levels_; ++l) {
    a0 >>= 1, a1 >>= 1, b0 >>= 1, b1 >>= 1;
    const float* child = &mip_[off_[l - 1]];
    const int cw = w_[l - 1], ch = hgt_[l - 1];
    for (int b = b0; b <= b1; ++b) {
      for (int a = a0; a <= a1; ++a) {
        const int ca = 2 * a, cb = 2 * b, ca1 = std::min(ca + 1, cw - 1), cb1 = std::min(cb + 1, ch - 1);
        const float m = std::max(std::max(child[static_cast<size_t>(cb) * cw + ca], child[static_cast<size_t>(cb) * cw + ca1]),
                                 std::max(child[static_cast<size_t>(cb1) * cw + ca], child[static_cast<size_t>(cb1) * cw + ca1]));
        mip_[off_[l] + static_cast<size_t>(b) * w_[l] + a] = m;
      }
    }
  }
  max_ = mip_.back();
}

double Heightfield::height(double x, double y) const {
  const double gx = std::clamp((x - x0_) / cell_, 0.0, nx_ - 1.000001);
  const double gy = std::clamp((y - y0_) / cell_, 0.0, ny_ - 1.000001);
  const int i = static_cast<int>(gx), j = static_cast<int>(gy);
  const double u = gx - i, v = gy - j;
  return (1 - v) * ((1 - u) * at(i, j) + u * at(i + 1, j)) + v * ((1 - u) * at(i, j + 1) + u * at(i + 1, j + 1));
}

void Heightfield::gradient(double x, double y, double* dhdx, double* dhdy) const {
  const double gx = std::clamp((x - x0_) / cell_, 0.0, nx_ - 1.000001);
  const double gy = std::clamp((y - y0_) / cell_, 0.0, ny_ - 1.000001);
  const int i = static_cast<int>(gx), j = static_cast<int>(gy);
  const double u = gx - i, v = gy - j;
  const double h00 = at(i, j), h10 = at(i + 1, j), h01 = at(i, j + 1), h11 = at(i + 1, j + 1);
  *dhdx = ((h10 - h00) + (h00 - h10 - h01 + h11) * v) / cell_;
  *dhdy = ((h01 - h00) + (h00 - h10 - h01 + h11) * u) / cell_;
}

bool Heightfield::hit_cell(int i, int j, const Vec3& o, const Vec3& d, double ta, double tb, double* t,
                           Vec3* normal) const {
  const double h00 = at(i, j), h10 = at(i + 1, j), h01 = at(i, j + 1), h11 = at(i + 1, j + 1);
  const double zmin = o.z + d.z * (d.z < 0 ? tb : ta);
  if (zmin > std::max(std::max(h00, h10), std::max(h01, h11))) return false;
  // Patch h(u, v) = h00 + a u + b v + e u v with u, v linear in t.
  const double a = h10 - h00, b = h01 - h00, e = h00 - h10 - h01 + h11;
  const double u0 = (o.x - x0_) / cell_ - i, v0 = (o.y - y0_) / cell_ - j;
  const double du = d.x / cell_, dv = d.y / cell_;
  const double c0 = h00 + a * u0 + b * v0 + e * u0 * v0;
  const double c1 = a * du + b * dv + e * (u0 * dv + v0 * du);
  const double c2 = e * du * dv;
  // f(t) = ray z - surface z; the first t in [ta, tb] with f <= 0.
  auto f = [&](double s) { return (o.z - c0) + (d.z - c1) * s - c2 * s * s; };
  double hit = kInf;
  if (f(ta) <= 0) {
    hit = ta;
  } else if (std::abs(c2) < 1e-14) {
    const double slope = d.z - c1;
    if (slope < 0) hit = (o.z - c0) / -slope;
  } else {
    // -c2 s^2 + (d.z - c1) s + (o.z - c0) = 0, solved without cancellation.
    const double A = -c2, B = d.z - c1, C = o.z - c0;
    const double disc = B * B - 4 * A * C;
    if (disc >= 0) {
      const double q = -0.5 * (B + std::copysign(std::sqrt(disc), B));
      double r1 = q / A, r2 = q != 0 ? C / q : kInf;
      if (r1 > r2) std::swap(r1, r2);
      hit = r1 >= ta ? r1 : r2;
    }
  }
  if (!(hit >= ta && hit <= tb)) return false;
  *t = hit;
  const double u = u0 + du * hit, v = v0 + dv * hit;
  *normal = normalized({-(a + e * v) / cell_, -(b + e * u) / cell_, 1.0});
  return true;
}

bool Heightfield::raycast(const Vec3& o, const Vec3& d, double t_min, double t_max, double* t, Vec3* normal) const {
  if (empty()) return false;
  double t0 = t_min, t1 = t_max;
  if (!clip(o.x, d.x, x0_, x1(), &t0, &t1) || !clip(o.y, d.y, y0_, y1(), &t0, &t1)) return false;
  // Above the highest vertex nothing can be hit.
  if (!clip(o.z, d.z, -kInf, max_, &t0, &t1)) return false;
  // A descending ray that starts above the lowest vertex hits by the time it reaches it.
  if (d.z < 0 && o.z + d.z * t0 >= min_) t1 = std::min(t1, (min_ - o.z) / d.z * (1 + 1e-12) + 1e-9);
  // The ray in cell units; a zero direction component never reaches a boundary.
  const double inv = 1.0 / cell_, gx = (o.x - x0_) * inv, gy = (o.y - y0_) * inv;
  const double dgx = d.x * inv, dgy = d.y * inv;
  const bool pos_x = dgx >= 0, pos_y = dgy >= 0;
  const double idx = dgx != 0 ? 1.0 / dgx : kInf, idy = dgy != 0 ? 1.0 / dgy : kInf;
  const int ncx = nx_ - 1, ncy = ny_ - 1;
  int ix = std::clamp(static_cast<int>(std::floor(gx + dgx * t0)), 0, ncx - 1);
  int iy = std::clamp(static_cast<int>(std::floor(gy + dgy * t0)), 0, ncy - 1);
  // Start at blocks about as long as the ray's footprint; larger ones would
  // only be descended through.
  const auto extent = static_cast<unsigned>(std::min(1e9, (t1 - t0) * std::max(std::abs(dgx), std::abs(dgy)) + 2));
  int level = std::min(levels_ - 1, 32 - __builtin_clz(extent - 1));  // ceil(log2(extent)), extent >= 2
  double ta = t0;
  // Each step either descends into the current block or moves to the next
  // one; both outcomes are computed and one is selected, because which one
  // it is depends on the data and would mispredict as a branch.
  for (int guard = 4 * (ncx + ncy) + 8 * levels_; guard > 0; --guard) {
    const int a = ix >> level, b = iy >> level;
    // Exit of the block (a, b) of this level: the nearer of its x and y sides ahead.
    const double tx = dgx != 0 ? ((pos_x ? (a + 1) << level : a << level) - gx) * idx : kInf;
    const double ty = dgy != 0 ? ((pos_y ? (b + 1) << level : b << level) - gy) * idy : kInf;
    const bool exit_x = tx <= ty;
    const double tb = std::max(ta, std::min(exit_x ? tx : ty, t1));
    const double zmin = o.z + d.z * (d.z < 0 ? tb : ta);
    const bool below = zmin <= node_max(level, a, b);
    if (below && level == 0 && hit_cell(ix, iy, o, d, ta, tb, t, normal)) return true;
    // Into the neighbouring block: the exit axis steps exactly, the other
    // coordinate stays inside the rows (columns) of the block just left.
    const int blk = exit_x ? a : b, other_blk = exit_x ? b : a;
    const bool pos = exit_x ? pos_x : pos_y;
    const int step = pos ? (blk + 1) << level : (blk << level) - 1;
    const int other_n = exit_x ? ncy : ncx;
    const int other = std::clamp(ifloor(exit_x ? gy + dgy * tb : gx + dgx * tb), other_blk << level,
                                 std::min(other_n, (other_blk + 1) << level) - 1);
    const bool descend = below && level > 0;
    if (!descend && (tb >= t1 || step < 0 || step >= (exit_x ? ncx : ncy))) return false;
    // Climb to the largest block newly entered (as many levels as the block
    // index carries or borrows bits); a parent the ray is still inside
    // already failed the test, so climbing into it would only repeat it.
    const int climb = std::min(__builtin_ctz(static_cast<unsigned>(pos ? ~blk : blk | (1 << 30))), levels_ - 1 - level);
    level = descend ? level - 1 : level + climb;
    ix = descend ? ix : (exit_x ? step : other);
    iy = descend ? iy : (exit_x ? other : step);
    ta = descend ? ta : tb;
  }
  return false;
}

bool Heightfield::raycast_reference(const Vec3& o, const Vec3& d, double t_min, double t_max, double* t,
                                    Vec3* normal) const {
  if (empty()) return false;
  double t0 = t_min, t1 = t_max;
  if (!clip(o.x, d.x, x0_, x1(), &t0, &t1) || !clip(o.y, d.y, y0_, y1(), &t0, &t1)) return false;
  return dda((o.x - x0_) / cell_, (o.y - y0_) / cell_, d.x / cell_, d.y / cell_, t0, t1, nx_ - 1, ny_ - 1,
             [&](int i, int j, double ca, double cb) {
               if (node_max(0, i, j) == -std::numeric_limits<float>::infinity()) return false;  // bare (set_base)
               return hit_cell(i, j, o, d, ca, cb, t, normal);
             });
}

}  // namespace sensvla::sim
