// Regular-grid heightfield with exact ray casting, used for the terrain and
// for the material pile (whose cells the bucket digs away).
//
// Heights live on vertices: vertex (i, j) is at (x0 + i*cell, y0 + j*cell),
// i < nx, j < ny, row-major with i fastest. The surface inside a cell is the
// bilinear patch through its four corners, so along a ray it is a quadratic
// in t and each cell is intersected exactly (no marching error). A coarse
// grid of tiles (kTile x kTile cells) keeps each tile's highest vertex; a
// ray skips whole tiles whose top it passes above, which is what makes
// grazing lidar rays over gentle terrain cheap.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "sim/geometry.h"

namespace sensvla::sim {

class Heightfield {
 public:
  static constexpr int kTile = 8;  // cells per tile side

  Heightfield() = default;
  Heightfield(double x0, double y0, double cell, int nx, int ny, float fill = 0.f);

  double x0() const { return x0_; }
  double y0() const { return y0_; }
  double cell() const { return cell_; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  double x1() const { return x1_; }  // x0 + (nx - 1) * cell
  double y1() const { return y1_; }
  bool empty() const { return nx_ < 2 || ny_ < 2; }

  float at(int i, int j) const { return h_[static_cast<size_t>(j) * nx_ + i]; }
  void set(int i, int j, float h) { h_[static_cast<size_t>(j) * nx_ + i] = h; }
  // Recomputes tile maxima after set(); the whole grid, or the tiles
  // touching the vertex box [i0, i1] x [j0, j1].
  void update_tiles();
  void update_tiles(int i0, int j0, int i1, int j1);
  double max_height() const { return max_; }
  // An upper bound on the surface over the rectangle [x0, x1] x [y0, y1]:
  // the highest tile maximum among the tiles it touches (-infinity when it
  // misses the grid).
  double max_height(double x0, double y0, double x1, double y1) const;
  // An upper bound on the surface's gradient norm |grad h|: the largest
  // vertex step along x plus the largest along y, over the cell size (a
  // bilinear patch's gradient lies between its edges' slopes). A partial
  // update_tiles() only raises it, so it stays a bound after digging.
  double max_slope() const { return max_slope_; }

  // height() from copies of the grid's fields, for a loop that stores
  // doubles (which might alias the members, so each point would reload
  // them): the BEV labels sample two grids per cell.
  struct Sampler {
    double x0, y0, inv_cell, gx_max, gy_max;
    const float* h;
    std::ptrdiff_t row;
    double height(double x, double y) const {
      const double gx = std::clamp((x - x0) * inv_cell, 0.0, gx_max);
      const double gy = std::clamp((y - y0) * inv_cell, 0.0, gy_max);
      const int i = static_cast<int>(gx), j = static_cast<int>(gy);
      const double u = gx - i, v = gy - j;
      const float* p = h + j * row + i;
      return (1 - v) * ((1 - u) * p[0] + u * p[1]) + v * ((1 - u) * p[row] + u * p[row + 1]);
    }
  };
  Sampler sampler() const { return {x0_, y0_, inv_cell_, nx_ - 1.000001, ny_ - 1.000001, h_.data(), nx_}; }
  // Bilinear height at (x, y); positions outside the grid take the nearest
  // edge value.
  double height(double x, double y) const { return sampler().height(x, y); }
  // Gradient (dh/dx, dh/dy) of the bilinear surface at (x, y).
  void gradient(double x, double y, double* dhdx, double* dhdy) const;

  // First intersection of o + t d (t in [t_min, t_max]) with the surface
  // over the grid's footprint; fills *t and the unit surface normal.
  bool raycast(const Vec3& o, const Vec3& d, double t_min, double t_max, double* t, Vec3* normal) const;
  // The same with inv_d = reciprocal(d) given, for a caller casting one ray
  // against several grids.
  bool raycast(const Vec3& o, const Vec3& d, const Vec3& inv_d, double t_min, double t_max, double* t,
               Vec3* normal) const;
  // The same intersection by a plain DDA over every cell the ray crosses
  // (no tiles, no bounds): the reference the tests hold raycast() to.
  bool raycast_reference(const Vec3& o, const Vec3& d, double t_min, double t_max, double* t, Vec3* normal) const;
  // The stretch [*t0, *t1] of [t_min, t_max] over which o + t d lies over the
  // grid's footprint; false (and *t0, *t1 untouched) when there is none.
  // inv_d = reciprocal(d).
  bool footprint(const Vec3& o, const Vec3& d, const Vec3& inv_d, double t_min, double t_max, double* t0,
                 double* t1) const;

 private:
  // A ray in cell units: origin (gx, gy) relative to vertex (0, 0), cells
  // per unit t (dgx, dgy) and their inverses (infinite along a zero
  // component), computed once per ray so that no step of the walk divides.
  struct CellRay {
    double gx, gy, dgx, dgy, igx, igy, inv_cell;
  };
  CellRay cell_ray(const Vec3& o, const Vec3& d, const Vec3& inv_d) const;
  // raycast_reference()'s per-cell test, inlined into its walk; only the
  // exact patch solve is a call.
  [[gnu::always_inline]] inline bool hit_cell(int i, int j, const Vec3& o, const Vec3& d, const CellRay& r, double ta,
                                              double tb, double* t, Vec3* normal) const;
  bool solve_cell(int i, int j, const Vec3& o, const Vec3& d, const CellRay& r, double ta, double tb, double* t,
                  Vec3* normal) const;

  double x0_ = 0, y0_ = 0, cell_ = 1, inv_cell_ = 1;
  double x1_ = -1, y1_ = -1;  // the far edges, on every footprint test
  int nx_ = 0, ny_ = 0;
  // raycast()'s tile and cell walk over [t0, t1]; kDown: d.z < 0.
  template <bool kDown>
  bool walk(const Vec3& o, const Vec3& d, const CellRay& r, double t0, double t1, double* t, Vec3* normal) const;
  int tx_ = 0, ty_ = 0;  // tiles along x and y
  std::vector<float> h_;
  std::vector<float> cell_max_;  // highest corner of cell (i, j) at j * nx + i
  std::vector<float> tile_max_;
  double max_ = 0;
  double max_slope_ = 0;
};

}  // namespace sensvla::sim
