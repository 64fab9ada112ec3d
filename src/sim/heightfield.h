// Regular-grid heightfield with exact ray casting, used for the terrain and
// for the material pile (whose cells the bucket digs away).
//
// Heights live on vertices: vertex (i, j) is at (x0 + i*cell, y0 + j*cell),
// i < nx, j < ny, row-major with i fastest. The surface inside a cell is the
// bilinear patch through its four corners, so along a ray it is a quadratic
// in t and each cell is intersected exactly (no marching error). A maximum
// mip pyramid (level l: the highest vertex of each 2^l x 2^l block of cells)
// lets a ray skip every block it passes above with one comparison; the walk
// climbs to the largest block it newly enters and descends where the ray
// dips below a block's top, so grazing lidar rays over gentle terrain and camera rays
// running out towards the horizon take a few dozen steps, not one per cell.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

#include "sim/geometry.h"

namespace sensvla::sim {

class Heightfield {
 public:
  Heightfield() = default;
  Heightfield(double x0, double y0, double cell, int nx, int ny, float fill = 0.f);

  double x0() const { return x0_; }
  double y0() const { return y0_; }
  double cell() const { return cell_; }
  int nx() const { return nx_; }
  int ny() const { return ny_; }
  double x1() const { return x0_ + (nx_ - 1) * cell_; }
  double y1() const { return y0_ + (ny_ - 1) * cell_; }
  bool empty() const { return nx_ < 2 || ny_ < 2; }

  float at(int i, int j) const { return h_[static_cast<size_t>(j) * nx_ + i]; }
  void set(int i, int j, float h) { h_[static_cast<size_t>(j) * nx_ + i] = h; }
  // Recomputes the maximum pyramid after set(); the whole grid, or the
  // blocks touching the vertex box [i0, i1] x [j0, j1].
  void update_tiles();
  void update_tiles(int i0, int j0, int i1, int j1);
  double max_height() const { return max_; }
  // Optional per-vertex floor (same layout as the heights): a cell whose four
  // vertices all lie within 1 mm of it is empty and never hit, so the pile's
  // grid leaves the bare ground around and under it to the terrain. Call
  // before update_tiles().
  void set_base(std::vector<float> base) { base_ = std::move(base); }

  // Bilinear height at (x, y); positions outside the grid take the nearest edge value.
  double height(double x, double y) const;
  // Gradient (dh/dx, dh/dy) of the bilinear surface at (x, y).
  void gradient(double x, double y, double* dhdx, double* dhdy) const;

  // First intersection of o + t d (t in [t_min, t_max]) with the surface
  // over the grid's footprint; fills *t and the unit surface normal.
  bool raycast(const Vec3& o, const Vec3& d, double t_min, double t_max, double* t, Vec3* normal) const;
  // The same intersection by the pre-pyramid walk (a DDA over every cell
  // the ray crosses): the plain reference the tests hold raycast() to.
  bool raycast_reference(const Vec3& o, const Vec3& d, double t_min, double t_max, double* t, Vec3* normal) const;

 private:
  bool hit_cell(int i, int j, const Vec3& o, const Vec3& d, double ta, double tb, double* t, Vec3* normal) const;

  double x0_ = 0, y0_ = 0, cell_ = 1;
  int nx_ = 0, ny_ = 0;
  float node_max(int level, int a, int b) const { return mip_[off_[level] + static_cast<size_t>(b) * w_[level] + a]; }
  static constexpr int kMaxLevels = 24;
  std::vector<float> h_, base_;
  // Level l holds w_[l] x h_l blocks of 2^l x 2^l cells from offset off_[l];
  // level 0 is one cell (the highest of its four vertices), the last level one block.
  std::vector<float> mip_;
  int levels_ = 0;
  int w_[kMaxLevels] = {}, hgt_[kMaxLevels] = {};
  size_t off_[kMaxLevels] = {};
  double max_ = 0;
  double min_ = 0;  // lower bound of every vertex (exact after a full update)
};

}  // namespace sensvla::sim
