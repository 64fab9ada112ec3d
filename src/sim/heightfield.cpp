// Heightfield ray casting: a 2-D DDA over tiles, a second DDA over the cells
// of each tile the ray might touch, and an exact quadratic per cell. The ray
// is put in cell units once (CellRay); the walks then only multiply and add.
#include "sim/heightfield.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

namespace sensvla::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// floor() as an int without the libm call (no SSE4.1 rounding in the
// baseline x86-64 ISA); grid coordinates are small.
inline int ifloor(double x) {
  const int i = static_cast<int>(x);
  return i - (x < static_cast<double>(i));
}

// Visits the cells of a grid (unit cells, n_x by n_y) crossed by the 2-D ray
// g + t*dg for t in [t0, t1], in order; stops when visit returns true.
// (igx, igy) = (1/dgx, 1/dgy), infinite along a zero component.
template <class F>
bool dda(double gx, double gy, double dgx, double dgy, double igx, double igy, double t0, double t1, int n_x, int n_y,
         F&& visit) {
  const double px = gx + dgx * t0, py = gy + dgy * t0;
  int ix = std::clamp(ifloor(px), 0, n_x - 1);
  int iy = std::clamp(ifloor(py), 0, n_y - 1);
  const int sx = dgx > 0 ? 1 : -1, sy = dgy > 0 ? 1 : -1;
  const double ddx = std::abs(igx), ddy = std::abs(igy);
  double nx_t = dgx != 0 ? (dgx > 0 ? ix + 1 - gx : ix - gx) * igx : kInf;
  double ny_t = dgy != 0 ? (dgy > 0 ? iy + 1 - gy : iy - gy) * igy : kInf;
  // The step picks its axis by selects, not a branch: which axis comes next
  // follows the ray's slope in a pattern a branch predictor cannot learn.
  // Leaving the grid on either axis ends the walk through one unsigned test.
  double t = t0;
  while (t < t1) {
    const double tn = std::min({nx_t, ny_t, t1});
    if (visit(ix, iy, t, tn)) return true;
    t = tn;
    const bool step_x = nx_t <= ny_t;
    ix += step_x ? sx : 0, iy += step_x ? 0 : sy;
    nx_t += step_x ? ddx : 0.0, ny_t += step_x ? 0.0 : ddy;
    if (static_cast<unsigned>(ix) >= static_cast<unsigned>(n_x) || static_cast<unsigned>(iy) >= static_cast<unsigned>(n_y)) break;
  }
  return false;
}

// Clips [t0, t1] to the slab lo <= o + t d <= hi, with inv_d = 1 / d given;
// false when empty.
bool clip_inv(double o, double d, double inv_d, double lo, double hi, double* t0, double* t1) {
  if (d == 0) return o >= lo && o <= hi;
  double a = (lo - o) * inv_d, b = (hi - o) * inv_d;
  if (a > b) std::swap(a, b);
  *t0 = std::max(*t0, a), *t1 = std::min(*t1, b);
  return *t0 <= *t1;
}

// clip_inv() for a grid axis in cell units, [0, hi], with ig = 1 / dg.
bool clip_cells(double g, double dg, double ig, double hi, double* t0, double* t1) {
  if (dg == 0) return g >= 0 && g <= hi;
  double a = -g * ig, b = (hi - g) * ig;
  if (a > b) std::swap(a, b);
  *t0 = std::max(*t0, a), *t1 = std::min(*t1, b);
  return *t0 <= *t1;
}

}  // namespace

Heightfield::Heightfield(double x0, double y0, double cell, int nx, int ny, float fill)
    : x0_(x0), y0_(y0), cell_(cell), inv_cell_(1.0 / cell), nx_(nx), ny_(ny), h_(static_cast<size_t>(nx) * ny, fill) {
  x1_ = x0_ + (nx_ - 1) * cell_, y1_ = y0_ + (ny_ - 1) * cell_;
  tx_ = (nx_ - 1 + kTile - 1) / kTile;
  ty_ = (ny_ - 1 + kTile - 1) / kTile;
  cell_max_.assign(h_.size(), fill);
  tile_max_.assign(static_cast<size_t>(tx_) * ty_, fill);
  max_ = fill;
}

void Heightfield::update_tiles() {
  max_slope_ = 0;
  update_tiles(0, 0, nx_ - 1, ny_ - 1);
}

void Heightfield::update_tiles(int i0, int j0, int i1, int j1) {
  for (int j = std::max(0, j0 - 1); j <= std::min(ny_ - 2, j1); ++j)
    for (int i = std::max(0, i0 - 1); i <= std::min(nx_ - 2, i1); ++i)
      cell_max_[static_cast<size_t>(j) * nx_ + i] = std::max(std::max(at(i, j), at(i + 1, j)), std::max(at(i, j + 1), at(i + 1, j + 1)));
  const int a0 = std::max(0, (i0 - 1) / kTile), a1 = std::min(tx_ - 1, i1 / kTile);
  const int b0 = std::max(0, (j0 - 1) / kTile), b1 = std::min(ty_ - 1, j1 / kTile);
  for (int b = b0; b <= b1; ++b) {
    for (int a = a0; a <= a1; ++a) {
      float m = -std::numeric_limits<float>::infinity();
      for (int j = b * kTile; j <= std::min(ny_ - 1, (b + 1) * kTile); ++j)
        for (int i = a * kTile; i <= std::min(nx_ - 1, (a + 1) * kTile); ++i) m = std::max(m, at(i, j));
      tile_max_[static_cast<size_t>(b) * tx_ + a] = m;
    }
  }
  max_ = *std::max_element(tile_max_.begin(), tile_max_.end());
  float step_x = 0, step_y = 0;
  for (int j = std::max(0, j0 - 1); j <= std::min(ny_ - 1, j1 + 1); ++j)
    for (int i = std::max(0, i0 - 1); i <= std::min(nx_ - 1, i1 + 1); ++i) {
      if (i + 1 < nx_) step_x = std::max(step_x, std::abs(at(i + 1, j) - at(i, j)));
      if (j + 1 < ny_) step_y = std::max(step_y, std::abs(at(i, j + 1) - at(i, j)));
    }
  max_slope_ = std::max(max_slope_, (static_cast<double>(step_x) + step_y) / cell_);
}

void Heightfield::gradient(double x, double y, double* dhdx, double* dhdy) const {
  const double gx = std::clamp((x - x0_) * inv_cell_, 0.0, nx_ - 1.000001);
  const double gy = std::clamp((y - y0_) * inv_cell_, 0.0, ny_ - 1.000001);
  const int i = static_cast<int>(gx), j = static_cast<int>(gy);
  const double u = gx - i, v = gy - j;
  const double h00 = at(i, j), h10 = at(i + 1, j), h01 = at(i, j + 1), h11 = at(i + 1, j + 1);
  *dhdx = ((h10 - h00) + (h00 - h10 - h01 + h11) * v) * inv_cell_;
  *dhdy = ((h01 - h00) + (h00 - h10 - h01 + h11) * u) * inv_cell_;
}

double Heightfield::max_height(double x0, double y0, double x1, double y1) const {
  if (empty() || x1 < x0_ || y1 < y0_ || x0 > this->x1() || y0 > this->y1()) return -kInf;
  const double span = kTile * cell_;
  const int a0 = std::clamp(static_cast<int>((x0 - x0_) / span), 0, tx_ - 1);
  const int a1 = std::clamp(static_cast<int>((x1 - x0_) / span), 0, tx_ - 1);
  const int b0 = std::clamp(static_cast<int>((y0 - y0_) / span), 0, ty_ - 1);
  const int b1 = std::clamp(static_cast<int>((y1 - y0_) / span), 0, ty_ - 1);
  float m = -std::numeric_limits<float>::infinity();
  for (int b = b0; b <= b1; ++b)
    for (int a = a0; a <= a1; ++a) m = std::max(m, tile_max_[static_cast<size_t>(b) * tx_ + a]);
  return m;
}

Heightfield::CellRay Heightfield::cell_ray(const Vec3& o, const Vec3& d, const Vec3& inv_d) const {
  const double inv = inv_cell_;
  CellRay r;
  r.gx = (o.x - x0_) * inv, r.gy = (o.y - y0_) * inv, r.dgx = d.x * inv, r.dgy = d.y * inv;
  r.igx = d.x != 0 ? cell_ * inv_d.x : kInf, r.igy = d.y != 0 ? cell_ * inv_d.y : kInf;
  r.inv_cell = inv;
  return r;
}

bool Heightfield::hit_cell(int i, int j, const Vec3& o, const Vec3& d, const CellRay& r, double ta, double tb,
                           double* t, Vec3* normal) const {
  const double zmin = o.z + d.z * (d.z < 0 ? tb : ta);
  if (zmin > cell_max_[static_cast<size_t>(j) * nx_ + i]) return false;  // passes above
  return solve_cell(i, j, o, d, r, ta, tb, t, normal);
}

bool Heightfield::solve_cell(int i, int j, const Vec3& o, const Vec3& d, const CellRay& r, double ta, double tb,
                             double* t, Vec3* normal) const {
  const double h00 = at(i, j), h10 = at(i + 1, j), h01 = at(i, j + 1), h11 = at(i + 1, j + 1);
  // Patch h(u, v) = h00 + a u + b v + e u v with u, v linear in t.
  const double a = h10 - h00, b = h01 - h00, e = h00 - h10 - h01 + h11;
  const double u0 = r.gx - i, v0 = r.gy - j;
  const double du = r.dgx, dv = r.dgy;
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
  *normal = normalized({-(a + e * v) * r.inv_cell, -(b + e * u) * r.inv_cell, 1.0});
  return true;
}

// The tiles along [t0, t1] and, in each tile the ray might touch, its
// cells: dda() written out twice, so that the walk state stays in registers
// and a cell is addressed by one running index. The lowest point of a step
// is its far end on a falling ray (kDown) and its near end otherwise, a
// choice made once per ray. The arithmetic is dda()'s, so raycast() and
// raycast_reference() meet the same cells with the same t.
template <bool kDown>
bool Heightfield::walk(const Vec3& o, const Vec3& d, const CellRay& r, double t0, double t1, double* t,
                       Vec3* normal) const {
  const double oz = o.z, dz = d.z;
  const int sx = r.dgx > 0 ? 1 : -1, sy = r.dgy > 0 ? 1 : -1;
  const float* const cell_max = cell_max_.data();
  const float* const tile_max = tile_max_.data();
  const std::ptrdiff_t row = nx_, tile_row = tx_;
  const double rgx = r.gx, rgy = r.gy, rdgx = r.dgx, rdgy = r.dgy, rigx = r.igx, rigy = r.igy;
  // Tiles: the cell ray scaled by 1 / kTile, exactly (a power of two).
  constexpr double kT = 1.0 / kTile;
  const double gx = rgx * kT, gy = rgy * kT, dgx = rdgx * kT, dgy = rdgy * kT;
  const double igx = rigx * kTile, igy = rigy * kTile;
  int a = std::clamp(ifloor(gx + dgx * t0), 0, tx_ - 1);
  int b = std::clamp(ifloor(gy + dgy * t0), 0, ty_ - 1);
  const double tdx = std::abs(igx), tdy = std::abs(igy);
  double tnx = dgx != 0 ? (dgx > 0 ? a + 1 - gx : a - gx) * igx : kInf;
  double tny = dgy != 0 ? (dgy > 0 ? b + 1 - gy : b - gy) * igy : kInf;
  const double cdx = std::abs(rigx), cdy = std::abs(rigy);
  std::ptrdiff_t tile = b * tile_row + a;
  double ta = t0;
  while (ta < t1) {
    const double tb = std::min(std::min(tnx, tny), t1);
    if (!(oz + dz * (kDown ? tb : ta) > tile_max[tile])) {
      // The tile's cells along [ta, tb], in tile-local cell units.
      const double cx = rgx - a * kTile, cy = rgy - b * kTile;
      const int ncx = std::min(kTile, nx_ - 1 - a * kTile), ncy = std::min(kTile, ny_ - 1 - b * kTile);
      int i = std::clamp(ifloor(cx + rdgx * ta), 0, ncx - 1);
      int j = std::clamp(ifloor(cy + rdgy * ta), 0, ncy - 1);
      double cnx = rdgx != 0 ? (rdgx > 0 ? i + 1 - cx : i - cx) * rigx : kInf;
      double cny = rdgy != 0 ? (rdgy > 0 ? j + 1 - cy : j - cy) * rigy : kInf;
      std::ptrdiff_t cell = (static_cast<std::ptrdiff_t>(b) * kTile + j) * row + a * kTile + i;
      double ca = ta;
      while (ca < tb) {
        const double cb = std::min(std::min(cnx, cny), tb);
        if (!(oz + dz * (kDown ? cb : ca) > cell_max[cell]) &&
            solve_cell(a * kTile + i, b * kTile + j, o, d, r, ca, cb, t, normal))
          return true;
        ca = cb;
        const bool step_x = cnx <= cny;
        i += step_x ? sx : 0, j += step_x ? 0 : sy;
        cell += step_x ? sx : sy * row;
        cnx += step_x ? cdx : 0.0, cny += step_x ? 0.0 : cdy;
        if (static_cast<unsigned>(i) >= static_cast<unsigned>(ncx) || static_cast<unsigned>(j) >= static_cast<unsigned>(ncy))
          break;
      }
    }
    ta = tb;
    const bool step_x = tnx <= tny;
    a += step_x ? sx : 0, b += step_x ? 0 : sy;
    tile += step_x ? sx : sy * tile_row;
    tnx += step_x ? tdx : 0.0, tny += step_x ? 0.0 : tdy;
    if (static_cast<unsigned>(a) >= static_cast<unsigned>(tx_) || static_cast<unsigned>(b) >= static_cast<unsigned>(ty_))
      break;
  }
  return false;
}

bool Heightfield::raycast(const Vec3& o, const Vec3& d, double t_min, double t_max, double* t, Vec3* normal) const {
  return raycast(o, d, reciprocal(d), t_min, t_max, t, normal);
}

bool Heightfield::raycast(const Vec3& o, const Vec3& d, const Vec3& inv_d, double t_min, double t_max, double* t,
                          Vec3* normal) const {
  if (empty()) return false;
  const CellRay r = cell_ray(o, d, inv_d);
  double t0 = t_min, t1 = t_max;
  // The footprint in cell units, by the inverses the walk needs anyway.
  if (!clip_cells(r.gx, r.dgx, r.igx, nx_ - 1, &t0, &t1) || !clip_cells(r.gy, r.dgy, r.igy, ny_ - 1, &t0, &t1))
    return false;
  // Above the highest vertex nothing can be hit.
  if (d.z == 0) {
    if (o.z > max_) return false;
  } else {
    const double a = (max_ - o.z) * inv_d.z;
    (d.z > 0 ? t1 : t0) = d.z > 0 ? std::min(t1, a) : std::max(t0, a);
    if (t0 > t1) return false;
  }
  // Tiles are 8 cells: an exact binary scaling of the cell ray. (A level of
  // 8 x 8-tile maxima above them cost more to enter than it saved once
  // lidar and camera casts start near their hits: docs/benchmarks.md.)
  return d.z < 0 ? walk<true>(o, d, r, t0, t1, t, normal) : walk<false>(o, d, r, t0, t1, t, normal);
}

bool Heightfield::footprint(const Vec3& o, const Vec3& d, const Vec3& inv_d, double t_min, double t_max, double* t0,
                            double* t1) const {
  double a = t_min, b = t_max;
  if (empty() || !clip_inv(o.x, d.x, inv_d.x, x0_, x1(), &a, &b) || !clip_inv(o.y, d.y, inv_d.y, y0_, y1(), &a, &b))
    return false;
  *t0 = a, *t1 = b;
  return true;
}

bool Heightfield::raycast_reference(const Vec3& o, const Vec3& d, double t_min, double t_max, double* t,
                                    Vec3* normal) const {
  if (empty()) return false;
  const Vec3 inv_d = reciprocal(d);
  double t0 = t_min, t1 = t_max;
  if (!clip_inv(o.x, d.x, inv_d.x, x0_, x1(), &t0, &t1) || !clip_inv(o.y, d.y, inv_d.y, y0_, y1(), &t0, &t1)) return false;
  const CellRay r = cell_ray(o, d, inv_d);
  return dda(r.gx, r.gy, r.dgx, r.dgy, r.igx, r.igy, t0, t1, nx_ - 1, ny_ - 1,
             [&](int i, int j, double ca, double cb) { return hit_cell(i, j, o, d, r, ca, cb, t, normal); });
}

}  // namespace sensvla::sim
