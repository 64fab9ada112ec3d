// Scene generators. Sizes are those of a mid-size loader's work place:
// piles 6-9 m in radius at the material's angle of repose, a hopper or a
// haul truck on the side of a V-cycle, tunnels 5-8 m wide and 4.5-6 m high
// whose bends keep a radius of 25 m or more (what a loader can drive).
#include "sim/scene.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace sensvla::sim {
namespace {

// 0 below 0, 1 above 6, smooth in between.
double ramp(double x) {
  const double u = std::clamp(x / 6.0, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}

void build_terrain(World& w, Rng& rng) {
  w.terrain = Heightfield(-160, -160, 0.5, 641, 641);
  double amp[3], kx[3], ky[3], ph[3];
  for (int k = 0; k < 3; ++k) {
    amp[k] = rng.uniform(0.08, 0.25);
    const double wl = rng.uniform(25, 80), dir = rng.uniform(0, M_PI);
    kx[k] = 2 * M_PI / wl * std::cos(dir), ky[k] = 2 * M_PI / wl * std::sin(dir), ph[k] = rng.uniform(0, 2 * M_PI);
  }
  // Berms: low ridges bounding the work area on three sides.
  const double berm_y = rng.uniform(30, 38), berm_x = rng.uniform(-32, -26), berm_h = rng.uniform(1.0, 1.8);
  // Each wave sin(kx x + ky y + ph) = sin(kx x) cos(ky y + ph) + cos(kx x) sin(ky y + ph)
  // and each berm term depends on x or y alone: per-column and per-row
  // tables instead of three sines and two exponentials per vertex.
  const int nx = w.terrain.nx(), ny = w.terrain.ny();
  std::vector<double> sx(3 * nx), cx(3 * nx), sy(3 * ny), cy(3 * ny), bx(nx), by(ny);
  for (int i = 0; i < nx; ++i) {
    const double x = w.terrain.x0() + i * w.terrain.cell(), dx = std::abs(x - berm_x);
    for (int k = 0; k < 3; ++k) sx[3 * i + k] = std::sin(kx[k] * x), cx[3 * i + k] = std::cos(kx[k] * x);
    bx[i] = berm_h * std::exp(-dx * dx / 3.0);
  }
  for (int j = 0; j < ny; ++j) {
    const double y = w.terrain.y0() + j * w.terrain.cell(), dy = std::abs(std::abs(y) - berm_y);
    for (int k = 0; k < 3; ++k) sy[3 * j + k] = std::sin(ky[k] * y + ph[k]), cy[3 * j + k] = std::cos(ky[k] * y + ph[k]);
    by[j] = berm_h * std::exp(-dy * dy / 3.0);
  }
  for (int j = 0; j < ny; ++j) {
    const double y = w.terrain.y0() + j * w.terrain.cell();
    for (int i = 0; i < nx; ++i) {
      const double x = w.terrain.x0() + i * w.terrain.cell();
      double h = 0;
      for (int k = 0; k < 3; ++k) h += amp[k] * (sx[3 * i + k] * cy[3 * j + k] + cx[3 * i + k] * sy[3 * j + k]);
      // Each berm ends in a 6 m taper, not a cliff.
      h += by[j] * ramp(x - (berm_x - 8)) * ramp(86 - x);
      h += bx[i] * ramp(berm_y + 6 - std::abs(y));
      w.terrain.set(i, j, static_cast<float>(h));
    }
  }
}

// Elongated cone (a ridge of half-length `ridge` along y) at the angle of
// repose, flat-topped at `cap`.
void build_pile(World& w, Rng& rng, double px, double py, double radius) {
  const double ridge = rng.uniform(1.5, 5.0), cap = rng.uniform(3.8, 5.0);
  w.pile_repose = rng.uniform(0.58, 0.70);
  const double half = radius + ridge + 1.0, cell = 0.5 * w.terrain.cell();
  // The corner on a terrain vertex at or below (px - half, py - half): every
  // pile cell is a quarter of a terrain cell, so where no material lies the
  // pile is the terrain exactly; one terrain cell more keeps [p - half, p + half] covered.
  const int n = static_cast<int>((2 * half + w.terrain.cell()) / cell) + 1;
  const double x0 = w.terrain.x0() + std::floor((px - half - w.terrain.x0()) / w.terrain.cell()) * w.terrain.cell();
  const double y0 = w.terrain.y0() + std::floor((py - half - w.terrain.y0()) / w.terrain.cell()) * w.terrain.cell();
  w.pile = Heightfield(x0, y0, cell, n, n);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double x = x0 + i * cell, y = y0 + j * cell;
      const double dy = std::max(0.0, std::abs(y - py) - ridge);
      const double dist = std::hypot(x - px, dy);
      const double material = std::min(cap, std::max(0.0, (radius - dist) * std::tan(w.pile_repose)));
      w.pile.set(i, j, static_cast<float>(w.ground_height(x, y) + material));
    }
  }
}

void add_dump_target(Scene& s, Rng& rng) {
  World& w = s.world;
  LoadingSite& site = s.site;
  const double gz = w.ground_height(site.dump_x, site.dump_y);
  const double yaw = std::atan2(site.dump_dir_y, site.dump_dir_x);
  site.truck = rng.chance(0.5);
  if (!site.truck) {  // hopper on four legs
    const double leg = rng.uniform(0.6, 0.9), depth = rng.uniform(1.4, 1.8);  // rim 2.0-2.7 m
    w.boxes.push_back({{site.dump_x, site.dump_y, gz + leg + 0.5 * depth}, yaw, {2.0, 2.2, 0.5 * depth}});
    site.dump_box = static_cast<int>(w.boxes.size()) - 1;
    const double c = std::cos(yaw), sn = std::sin(yaw);
    for (double lx : {-1.7, 1.7})
      for (double ly : {-1.9, 1.9})
        w.cylinders.push_back({site.dump_x + c * lx - sn * ly, site.dump_y + sn * lx + c * ly, 0.18, gz - 0.2, gz + leg});
    w.dump_name = "hopper";
  } else {  // haul truck side-on to the approach: chassis, bed, cab
    const double ty = yaw + M_PI_2, c = std::cos(ty), sn = std::sin(ty);
    w.boxes.push_back({{site.dump_x, site.dump_y, gz + 1.3 + 0.6}, ty, {3.2, 1.3, 0.6}});  // bed, rim 2.5 m
    site.dump_box = static_cast<int>(w.boxes.size()) - 1;
    w.boxes.push_back({{site.dump_x, site.dump_y, gz + 0.9}, ty, {4.2, 1.1, 0.7}});        // chassis
    w.boxes.push_back({{site.dump_x + 4.3 * c, site.dump_y + 4.3 * sn, gz + 1.7}, ty, {0.9, 1.3, 1.5}});  // cab
    w.dump_name = "truck";
  }
}

void scatter_rocks(Scene& s, Rng& rng) {
  World& w = s.world;
  const int n = rng.integer(8, 18);
  for (int k = 0, tries = 0; k < n && tries < 500; ++tries) {
    const double x = rng.uniform(-25, 70), y = rng.uniform(-34, 34);
    // Keep the V-cycle clear: away from the start, the pile line and the dump target.
    const double d_start = std::hypot(x - s.start_x, y - s.start_y);
    const double d_dump = std::hypot(x - s.site.dump_x, y - s.site.dump_y);
    const double d_pile = std::hypot(x - s.site.pile_x, y - s.site.pile_y);
    const bool near_line = std::abs(y - s.site.approach_y) < 9 && x > s.start_x - 12 && x < s.site.pile_x;
    const double vx = s.site.approach_x, vy = s.site.approach_y;
    const bool near_v = std::hypot(x - vx, y - vy) < 16 || std::abs(x - vx) < 10;
    if (d_start < 12 || d_dump < 14 || d_pile < 14 || near_line || near_v) continue;
    const double r = rng.uniform(0.3, 1.1);
    w.spheres.push_back({{x, y, w.ground_height(x, y) + 0.35 * r}, r, Material::Rock});
    ++k;
  }
}

}  // namespace

const char* scenario_name(Scenario s) { return s == Scenario::Loading ? "loading" : "driving"; }

Scene make_loading_scene(Rng& rng) {
  Scene s;
  s.scenario = Scenario::Loading;
  World& w = s.world;
  w.underground = false;
  build_terrain(w, rng);
  const double radius = rng.uniform(6.5, 8.5);
  s.site.pile_x = rng.uniform(30, 36), s.site.pile_y = rng.uniform(-3, 3);
  build_pile(w, rng, s.site.pile_x, s.site.pile_y, radius);
  // V-cycle: the reversal point sits 12 m short of the pile toe; the dump
  // target lies 11 m from it, 60-70 deg off the pile line.
  s.site.face_dir_x = 1, s.site.face_dir_y = 0;
  s.site.approach_x = s.site.pile_x - radius - 12, s.site.approach_y = s.site.pile_y;
  s.site.dump_side = rng.chance(0.5) ? 1 : -1;
  const double ang = s.site.dump_side * rng.uniform(1.05, 1.22), dist = rng.uniform(11, 13);
  s.site.dump_dir_x = std::cos(ang), s.site.dump_dir_y = std::sin(ang);
  s.site.dump_x = s.site.approach_x + dist * s.site.dump_dir_x;
  s.site.dump_y = s.site.approach_y + dist * s.site.dump_dir_y;
  s.start_x = s.site.approach_x - rng.uniform(4, 10), s.start_y = s.site.approach_y + rng.uniform(-2, 2);
  s.start_yaw = rng.uniform(-0.15, 0.15);
  add_dump_target(s, rng);
  scatter_rocks(s, rng);
  const double sun_el = rng.uniform(0.4, 1.1), sun_az = rng.uniform(-M_PI, M_PI);
  w.sun_dir = {std::cos(sun_el) * std::cos(sun_az), std::cos(sun_el) * std::sin(sun_az), std::sin(sun_el)};
  w.dust = rng.uniform(0.001, 0.006);
  w.finalize();
  return s;
}

Scene make_tunnel_scene(Rng& rng, double duration_s) {
  Scene s;
  s.scenario = Scenario::Driving;
  World& w = s.world;
  w.underground = true;
  const double length = std::clamp(3.2 * duration_s + 30, 80.0, 3000.0), step = 2.0;
  const double base_half = rng.uniform(2.5, 4.0), height = rng.uniform(4.5, 6.0);
  std::vector<double> xs{0}, ys{0}, hw, hs;
  double heading = 0, kappa = 0, kappa_goal = 0, next_change = 0, x = 0, y = 0;
  for (double d = 0; d < length; d += step) {
    if (d >= next_change) {  // a new bend or straight every 20-50 m
      kappa_goal = rng.chance(0.35) ? 0.0 : rng.uniform(-1.0 / 25, 1.0 / 25);
      next_change = d + rng.uniform(20, 50);
    }
    kappa += std::clamp(kappa_goal - kappa, -step / 400.0, step / 400.0);  // curvature ramps over >= 10 m
    heading += kappa * step;
    x += step * std::cos(heading), y += step * std::sin(heading);
    xs.push_back(x), ys.push_back(y);
    const double slow = 0.3 * std::sin(d / 37.0 + rng.uniform(0, 0.05));
    hw.push_back(std::clamp(base_half + slow + rng.uniform(-0.08, 0.08), 2.5, 4.0));
    hs.push_back(height + rng.uniform(-0.1, 0.1));
  }
  w.tunnel.build(xs, ys, hw, hs, 1.0 / (base_half * base_half));
  const int nseg = static_cast<int>(w.tunnel.segments().size());
  const int branches = rng.integer(1, 3);
  for (int b = 0; b < branches; ++b) {
    const int seg = rng.integer(12, std::max(13, nseg - 12));
    if (w.tunnel.segments()[seg].branch >= 0 || w.tunnel.segments()[seg - 2].branch >= 0 ||
        w.tunnel.segments()[seg + 2].branch >= 0)
      continue;
    w.tunnel.add_branch(seg, rng.chance(0.5) ? 1 : -1, rng.uniform(4, 5), rng.uniform(8, 15), 4.0);
  }
  // Loose rocks along the walls, clear of the driving line.
  for (double d = rng.uniform(10, 20); d < length - 5; d += rng.uniform(12, 30)) {
    double cx, cy, tx, ty;
    w.tunnel.at_arclength(d, &cx, &cy, &tx, &ty);
    const int seg = w.tunnel.locate(cx, cy, 0);
    if (seg < 0) continue;
    const double side = rng.chance(0.5) ? 1 : -1, r = rng.uniform(0.2, 0.45);
    const double u = side * (w.tunnel.segments()[seg].half_width - r - 0.05);
    w.spheres.push_back({{cx - ty * u, cy + tx * u, 0.3 * r}, r, Material::Rock});
  }
  w.dust = rng.uniform(0.01, 0.03);
  s.start_x = 6 * std::cos(0.0), s.start_y = 0, s.start_yaw = 0;
  w.tunnel.at_arclength(6, &s.start_x, &s.start_y, &heading, &kappa);
  s.start_yaw = std::atan2(kappa, heading);
  w.finalize();
  return s;
}

Scene make_scene(Scenario scenario, Rng& rng, double duration_s) {
  return scenario == Scenario::Loading ? make_loading_scene(rng) : make_tunnel_scene(rng, duration_s);
}

}  // namespace sensvla::sim
