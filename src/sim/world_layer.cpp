// The parts of the world that change or are precomputed: the static BEV
// layer (objects and tunnel walls rasterised once per scene) and digging,
// which lowers pile vertices under the bucket lip and lets the cut face
// slump back to the angle of repose, conserving volume.
#include <algorithm>
#include <cmath>
#include <vector>

#include "sim/world.h"

namespace sensvla::sim {
namespace {

void put(World& w, int i, int j, Material m, double top) {
  if (i < 0 || j < 0 || i >= w.layer_nx || j >= w.layer_ny) return;
  const size_t k = static_cast<size_t>(j) * w.layer_nx + i;
  if (w.layer_class[k] == 0 || top > w.layer_top[k] || m == Material::None) {
    w.layer_class[k] = static_cast<uint8_t>(m);
    w.layer_top[k] = static_cast<float>(top);
  }
}

// Calls fn(i, j, x, y) for every layer cell centre inside the box [x0,x1] x [y0,y1].
template <class F>
void cells_in(const World& w, double x0, double y0, double x1, double y1, F&& fn) {
  const int i0 = std::max(0, static_cast<int>(std::floor((x0 - w.layer_x0) / w.layer_cell)));
  const int j0 = std::max(0, static_cast<int>(std::floor((y0 - w.layer_y0) / w.layer_cell)));
  const int i1 = std::min(w.layer_nx - 1, static_cast<int>(std::ceil((x1 - w.layer_x0) / w.layer_cell)));
  const int j1 = std::min(w.layer_ny - 1, static_cast<int>(std::ceil((y1 - w.layer_y0) / w.layer_cell)));
  for (int j = j0; j <= j1; ++j)
    for (int i = i0; i <= i1; ++i) fn(i, j, w.layer_x0 + (i + 0.5) * w.layer_cell, w.layer_y0 + (j + 0.5) * w.layer_cell);
}

void carve_tunnel(World& w) {
  const auto& segs = w.tunnel.segments();
  for (size_t s = 0; s < segs.size(); ++s) {
    const TunnelSegment& g = segs[s];
    const double r = g.length + 2 * g.half_width;
    cells_in(w, g.ax - r, g.ay - r, g.ax + r, g.ay + r, [&](int i, int j, double x, double y) {
      if (w.tunnel.locate(x, y, static_cast<int>(s)) != static_cast<int>(s)) return;
      double sc, u;
      w.tunnel.to_centreline(x, y, static_cast<int>(s), &sc, &u);
      if (std::abs(u) < g.half_width) put(w, i, j, Material::None, 0);
    });
  }
  for (const TunnelBranch& b : w.tunnel.branches()) {
    const double r = b.length + b.half_width;
    cells_in(w, b.ox - r, b.oy - r, b.ox + r, b.oy + r, [&](int i, int j, double x, double y) {
      const double s = (x - b.ox) * b.ex + (y - b.oy) * b.ey, u = -(x - b.ox) * b.ey + (y - b.oy) * b.ex;
      if (s > -0.3 && s < b.length && std::abs(u) < b.half_width) put(w, i, j, Material::None, 0);
    });
  }
}

}  // namespace

void World::rasterise_layer() {
  double x0, y0, x1, y1;
  if (underground) {
    x0 = y0 = 1e18, x1 = y1 = -1e18;
    for (const auto& g : tunnel.segments()) {
      x0 = std::min(x0, g.ax), y0 = std::min(y0, g.ay), x1 = std::max(x1, g.ax), y1 = std::max(y1, g.ay);
    }
    // Galleries reach at most ~20 m off the centreline; beyond the layer
    // classify() answers solid rock, as the layer itself does there.
    x0 -= 25, y0 -= 25, x1 += 25, y1 += 25;
  } else {
    // On the surface the layer only holds objects (classify() answers ground
    // and pile everywhere else), so it spans their footprints, not the whole
    // terrain: 100 x 80 m instead of 320 x 320 m of cells to fill per scene.
    x0 = y0 = 1e18, x1 = y1 = -1e18;
    auto cover = [&](double cx, double cy, double r) {
      x0 = std::min(x0, cx - r - 1), y0 = std::min(y0, cy - r - 1), x1 = std::max(x1, cx + r + 1), y1 = std::max(y1, cy + r + 1);
    };
    for (const Sphere& s : spheres) cover(s.centre.x, s.centre.y, s.radius);
    for (const Box& b : boxes) cover(b.centre.x, b.centre.y, std::hypot(b.half.x, b.half.y));
    for (const Cylinder& c : cylinders) cover(c.x, c.y, c.radius);
    if (x0 > x1) x0 = y0 = 0, x1 = y1 = 1;  // no objects: one empty patch
  }
  layer_x0 = x0, layer_y0 = y0, layer_inv_cell = 1 / layer_cell;
  layer_nx = static_cast<int>((x1 - x0) / layer_cell) + 1;
  layer_ny = static_cast<int>((y1 - y0) / layer_cell) + 1;
  const size_t n = static_cast<size_t>(layer_nx) * layer_ny;
  // Underground everything starts as rock and the corridor is carved out.
  layer_class.assign(n, static_cast<uint8_t>(underground ? Material::Wall : Material::None));
  layer_top.assign(n, underground ? 6.5f : 0.f);
  if (underground) carve_tunnel(*this);
  for (const Sphere& s : spheres) {
    const double r = s.radius;
    cells_in(*this, s.centre.x - r, s.centre.y - r, s.centre.x + r, s.centre.y + r, [&](int i, int j, double x, double y) {
      const double q = r * r - (x - s.centre.x) * (x - s.centre.x) - (y - s.centre.y) * (y - s.centre.y);
      if (q > 0) put(*this, i, j, s.material, s.centre.z + std::sqrt(q));
    });
  }
  for (const Box& b : boxes) {
    const double r = std::hypot(b.half.x, b.half.y), c = std::cos(b.yaw), s = std::sin(b.yaw);
    cells_in(*this, b.centre.x - r, b.centre.y - r, b.centre.x + r, b.centre.y + r, [&](int i, int j, double x, double y) {
      const double lx = c * (x - b.centre.x) + s * (y - b.centre.y), ly = -s * (x - b.centre.x) + c * (y - b.centre.y);
      if (std::abs(lx) <= b.half.x && std::abs(ly) <= b.half.y) put(*this, i, j, b.material, b.centre.z + b.half.z);
    });
  }
  for (const Cylinder& cy : cylinders) {
    const double r = cy.radius;
    cells_in(*this, cy.x - r, cy.y - r, cy.x + r, cy.y + r, [&](int i, int j, double x, double y) {
      if ((x - cy.x) * (x - cy.x) + (y - cy.y) * (y - cy.y) <= r * r) put(*this, i, j, cy.material, cy.z1);
    });
  }
}

double World::dig(double cx, double cy, double yaw, double half_len, double half_width, double cut_z,
                  double max_volume) {
  if (pile.empty() || max_volume <= 0) return 0;
  const double cell = pile.cell(), area = cell * cell, c = std::cos(yaw), s = std::sin(yaw);
  const double r = std::hypot(half_len, half_width) + 1.5;
  const int i0 = std::max(0, static_cast<int>((cx - r - pile.x0()) / cell));
  const int j0 = std::max(0, static_cast<int>((cy - r - pile.y0()) / cell));
  const int i1 = std::min(pile.nx() - 1, static_cast<int>((cx + r - pile.x0()) / cell) + 1);
  const int j1 = std::min(pile.ny() - 1, static_cast<int>((cy + r - pile.y0()) / cell) + 1);
  if (i0 > i1 || j0 > j1) return 0;
  double removed = 0;
  for (int j = j0; j <= j1 && removed < max_volume; ++j) {
    for (int i = i0; i <= i1 && removed < max_volume; ++i) {
      const double x = pile.x0() + i * cell, y = pile.y0() + j * cell;
      const double lx = c * (x - cx) + s * (y - cy), ly = -s * (x - cx) + c * (y - cy);
      if (std::abs(lx) > half_len || std::abs(ly) > half_width) continue;
      const double floor = std::max(cut_z, ground_height(x, y)), h = pile.at(i, j);
      if (h <= floor) continue;
      const double dh = std::min(h - floor, (max_volume - removed) / area);
      pile.set(i, j, static_cast<float>(h - dh));
      removed += dh * area;
    }
  }
  // Slump: material above the repose slope slides to the lower neighbour;
  // only material moves, so no vertex sinks below the ground under it.
  const double max_step = cell * std::tan(pile_repose);
  const int si0 = std::max(1, i0), si1 = std::min(pile.nx() - 2, i1), sj0 = std::max(1, j0), sj1 = std::min(pile.ny() - 2, j1);
  std::vector<float> ground;
  for (int j = sj0; j <= sj1; ++j)
    for (int i = si0; i <= si1; ++i) ground.push_back(static_cast<float>(ground_height(pile.x0() + i * cell, pile.y0() + j * cell)));
  for (int pass = 0; pass < 4; ++pass) {
    for (int j = sj0; j <= sj1; ++j) {
      for (int i = si0; i <= si1; ++i) {
        const int di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
        const float g = ground[static_cast<size_t>(j - sj0) * (si1 - si0 + 1) + (i - si0)];
        for (int k = 0; k < 4; ++k) {
          const float h = pile.at(i, j), hn = pile.at(i + di[k], j + dj[k]);
          if (h - hn > max_step && h > g) {
            const float move = std::min(h - g, static_cast<float>(0.5 * (h - hn - max_step)));
            pile.set(i, j, h - move);
            pile.set(i + di[k], j + dj[k], hn + move);
          }
        }
      }
    }
  }
  pile.update_tiles(std::max(0, i0 - 1), std::max(0, j0 - 1), std::min(pile.nx() - 1, i1 + 1),
                    std::min(pile.ny() - 1, j1 + 1));
  return removed;
}

}  // namespace sensvla::sim
