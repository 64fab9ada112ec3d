// World geometry: primitive intersections, the tunnel walk, the static BEV
// layer and digging. See world.h for the frames and the scene kinds.
#include "sim/world.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sensvla::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kCullMargin = 1.5;  // m: a lidar origin moves up to ~0.6 m during a sweep

// atan2 to ~1e-3 rad, enough to pick an azimuth bin (bins are 1.4 deg and
// objects are registered one bin wider on each side).
inline double fast_atan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double a = std::min(ax, ay) / std::max(ax, ay);
  const double s = a * a;
  double r = ((-0.0464964749 * s + 0.15931422) * s - 0.327622764) * s * a + a;
  if (ay > ax) r = M_PI_2 - r;
  if (x < 0) r = M_PI - r;
  return y < 0 ? -r : r;
}
inline int azimuth_bin(double a) {
  int b = static_cast<int>((a + M_PI) * (RayContext::kBins / (2 * M_PI)));
  return std::clamp(b, 0, RayContext::kBins - 1);
}

}  // namespace

const char* material_name(Material m) {
  switch (m) {
    case Material::None: return "none";
    case Material::Ground: return "ground";
    case Material::Pile: return "pile";
    case Material::Wall: return "wall";
    case Material::DumpTarget: return "dump_target";
    case Material::Rock: return "rock";
  }
  return "?";
}

double reflectivity(Material m) {
  switch (m) {
    case Material::Ground: return 0.30;
    case Material::Pile: return 0.40;
    case Material::Wall: return 0.22;
    case Material::DumpTarget: return 0.75;  // painted steel
    case Material::Rock: return 0.35;
    default: return 0.0;
  }
}

bool ray_box(const Box& b, const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) {
  return ray_box(b, std::cos(b.yaw), std::sin(b.yaw), o, d, t_min, t_max, hit);
}

bool ray_box(const Box& b, double c, double s, const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) {
  const Vec3 p = o - b.centre;
  const double lo[3] = {c * p.x + s * p.y, -s * p.x + c * p.y, p.z};
  const double ld[3] = {c * d.x + s * d.y, -s * d.x + c * d.y, d.z};
  const double half[3] = {b.half.x, b.half.y, b.half.z};
  double t0 = t_min, t1 = t_max;
  int axis = -1;
  double sign = 0;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(ld[k]) < 1e-15) {
      if (std::abs(lo[k]) > half[k]) return false;
      continue;
    }
    double a = (-half[k] - lo[k]) / ld[k], e = (half[k] - lo[k]) / ld[k];
    const double face = ld[k] > 0 ? -1.0 : 1.0;  // the face entered
    if (a > e) std::swap(a, e);
    if (a > t0) t0 = a, axis = k, sign = face;
    t1 = std::min(t1, e);
    if (t0 > t1) return false;
  }
  if (axis < 0) return false;  // origin inside the box
  Vec3 n_local{axis == 0 ? sign : 0, axis == 1 ? sign : 0, axis == 2 ? sign : 0};
  hit->t = t0;
  hit->normal = {c * n_local.x - s * n_local.y, s * n_local.x + c * n_local.y, n_local.z};
  hit->material = b.material;
  return true;
}

bool ray_sphere(const Sphere& sp, const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) {
  const Vec3 oc = o - sp.centre;
  const double a = dot(d, d), b = dot(oc, d), c = dot(oc, oc) - sp.radius * sp.radius;
  const double disc = b * b - a * c;
  if (disc < 0) return false;
  const double t = (-b - std::sqrt(disc)) / a;
  if (t < t_min || t > t_max) return false;
  hit->t = t;
  hit->normal = (1.0 / sp.radius) * (o + t * d - sp.centre);
  hit->material = sp.material;
  return true;
}

bool ray_cylinder(const Cylinder& cy, const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit) {
  const double px = o.x - cy.x, py = o.y - cy.y;
  double best = kInf;
  Vec3 normal;
  const double a = d.x * d.x + d.y * d.y;
  if (a > 1e-18) {
    const double b = px * d.x + py * d.y, c = px * px + py * py - cy.radius * cy.radius;
    const double disc = b * b - a * c;
    if (disc >= 0) {
      const double t = (-b - std::sqrt(disc)) / a;
      const double z = o.z + t * d.z;
      if (t >= t_min && t <= t_max && z >= cy.z0 && z <= cy.z1) {
        best = t;
        normal = {(px + t * d.x) / cy.radius, (py + t * d.y) / cy.radius, 0};
      }
    }
  }
  if (d.z < 0 && o.z > cy.z1) {  // top cap
    const double t = (cy.z1 - o.z) / d.z;
    const double x = px + t * d.x, y = py + t * d.y;
    if (t >= t_min && t <= t_max && t < best && x * x + y * y <= cy.radius * cy.radius) best = t, normal = {0, 0, 1};
  }
  if (best == kInf) return false;
  hit->t = best;
  hit->normal = normal;
  hit->material = cy.material;
  return true;
}

void World::finalize() {
  box_cos.clear(), box_sin.clear();
  for (const Box& b : boxes) box_cos.push_back(std::cos(b.yaw)), box_sin.push_back(std::sin(b.yaw));
  object_spheres.clear();
  for (size_t i = 0; i < object_count(); ++i) {
    Vec3 c;
    double r;
    bound_object(i, &c, &r);
    object_spheres.push_back({c.x, c.y, c.z, (r + 1e-3) * (r + 1e-3)});
  }
  if (!terrain.empty()) terrain.update_tiles();
  if (!pile.empty()) pile.update_tiles();
  rasterise_layer();
}

double World::ground_height(double x, double y) const { return terrain.empty() ? 0.0 : terrain.height(x, y); }

double World::pile_material(double x, double y) const {
  if (pile.empty() || x < pile.x0() || y < pile.y0() || x > pile.x1() || y > pile.y1()) return 0;
  return std::max(0.0, pile.height(x, y) - ground_height(x, y));
}

double World::surface_height(double x, double y) const { return ground_height(x, y) + pile_material(x, y); }

namespace {

// classify() with what it reads of the world copied once (see
// Heightfield::Sampler): the BEV labels call it for every cell.
struct Classifier {
  explicit Classifier(const World& w)
      : terrain(w.terrain.sampler()), pile(w.pile.sampler()), has_terrain(!w.terrain.empty()),
        has_pile(!w.pile.empty()), underground(w.underground), px0(w.pile.x0()), py0(w.pile.y0()),
        px1(w.pile.x1()), py1(w.pile.y1()), lx0(w.layer_x0), ly0(w.layer_y0), l_inv(w.layer_inv_cell),
        lnx(w.layer_nx), lny(w.layer_ny), layer_class(w.layer_class.data()), layer_top(w.layer_top.data()) {}

  void operator()(double x, double y, double* ground, double* top, Material* cls) const {
    const double g = has_terrain ? terrain.height(x, y) : 0.0;
    double m = 0;  // pile_material(x, y), without a second ground lookup
    if (has_pile && x >= px0 && y >= py0 && x <= px1 && y <= py1) m = std::max(0.0, pile.height(x, y) - g);
    double t = g + m;
    Material c = m > 0.05 ? Material::Pile : Material::Ground;
    const double fi = (x - lx0) * l_inv, fj = (y - ly0) * l_inv;
    if (!(fi >= 0 && fj >= 0 && fi < lnx && fj < lny)) {
      if (underground) c = Material::Wall, t = g + 5;  // solid rock around the tunnel
    } else {
      const size_t k = static_cast<size_t>(fj) * lnx + static_cast<size_t>(fi);  // floor: both are >= 0
      if (layer_class[k] != 0 && layer_top[k] > t) t = layer_top[k], c = static_cast<Material>(layer_class[k]);
    }
    *ground = g, *top = t, *cls = c;
  }

  Heightfield::Sampler terrain, pile;
  bool has_terrain, has_pile, underground;
  double px0, py0, px1, py1;
  double lx0, ly0, l_inv;
  int lnx, lny;
  const uint8_t* layer_class;
  const float* layer_top;
};

}  // namespace

void World::classify(double x, double y, int /*segment_hint*/, double* ground, double* top, Material* cls) const {
  Classifier(*this)(x, y, ground, top, cls);
}

void World::classify_many(int n, const double* x, const double* y, double* ground, double* top, Material* cls) const {
  const Classifier classify(*this);
  for (int i = 0; i < n; ++i) classify(x[i], y[i], &ground[i], &top[i], &cls[i]);
}

void World::bound_object(size_t index, Vec3* centre, double* radius) const {
  if (index < boxes.size()) {
    *centre = boxes[index].centre, *radius = norm(boxes[index].half);
    return;
  }
  index -= boxes.size();
  if (index < spheres.size()) {
    *centre = spheres[index].centre, *radius = spheres[index].radius;
    return;
  }
  const Cylinder& c = cylinders[index - spheres.size()];
  *centre = {c.x, c.y, 0.5 * (c.z0 + c.z1)};
  *radius = std::hypot(c.radius, 0.5 * (c.z1 - c.z0));
}

bool World::raycast_object(size_t index, const Vec3& o, const Vec3& d, double t_max, Hit* hit) const {
  if (index < boxes.size()) return ray_box(boxes[index], box_cos[index], box_sin[index], o, d, 0, t_max, hit);
  index -= boxes.size();
  if (index < spheres.size()) return ray_sphere(spheres[index], o, d, 0, t_max, hit);
  return ray_cylinder(cylinders[index - spheres.size()], o, d, 0, t_max, hit);
}

RayContext World::prepare_static(const Vec3& origin, int segment_hint) const {
  RayContext ctx;
  ctx.origin = origin;
  if (underground) ctx.segment = tunnel.locate(origin.x, origin.y, segment_hint);
  return ctx;
}

RayContext World::prepare(const Vec3& origin, double range, int segment_hint) const {
  RayContext ctx;
  ctx.origin = origin;
  ctx.nearest.fill(kInf);
  ctx.slope_max.fill(-kInf);
  ctx.slope_min.fill(kInf);
  if (underground) ctx.segment = tunnel.locate(origin.x, origin.y, segment_hint);
  for (size_t i = 0; i < object_count(); ++i) {
    Vec3 c;
    double r;
    bound_object(i, &c, &r);
    r += kCullMargin;
    const double dist = std::hypot(c.x - origin.x, c.y - origin.y);
    if (dist - r > range) continue;
    int b0 = 0, b1 = RayContext::kBins - 1;
    if (dist > r) {
      const double az = std::atan2(c.y - origin.y, c.x - origin.x), half = std::asin(r / dist);
      b0 = azimuth_bin(az - half) - 1, b1 = azimuth_bin(az + half) + 1;
      if (az - half < -M_PI) b0 = azimuth_bin(az - half + 2 * M_PI) - 1 - RayContext::kBins;
      if (az + half > M_PI) b1 = azimuth_bin(az + half - 2 * M_PI) + 1 + RayContext::kBins;
    }
    // |hit - ray origin| >= |centre - origin| - r: r carries the margin for
    // a ray origin that moved during the sweep.
    const double near = std::max(0.0, dist - r);
    // Every point of the sphere lies within horizontal run [dist - r,
    // dist + r] and rise [dz - r, dz + r] of the origin.
    double hi = kInf, lo = -kInf;
    if (dist > r) {
      const double top = c.z + r - origin.z, bottom = c.z - r - origin.z;
      hi = top / (top > 0 ? dist - r : dist + r);
      lo = bottom / (bottom < 0 ? dist - r : dist + r);
    }
    for (int b = b0; b <= b1; ++b) {
      const int k = (b + 2 * RayContext::kBins) % RayContext::kBins;
      ctx.bins[k].push_back(static_cast<uint16_t>(i));
      ctx.nearest[k] = std::min(ctx.nearest[k], near);
      ctx.slope_max[k] = std::max(ctx.slope_max[k], hi);
      ctx.slope_min[k] = std::min(ctx.slope_min[k], lo);
    }
  }
  for (auto& bin : ctx.bins) {  // a wrapped range may register an object twice
    std::sort(bin.begin(), bin.end());
    bin.erase(std::unique(bin.begin(), bin.end()), bin.end());
  }
  return ctx;
}

bool World::raycast_static(const Vec3& o, const Vec3& d, double t_min, double t_max, int segment, Hit* hit) const {
  bool found = false;
  double t;
  Vec3 n;
  // The ray's stretch [p0, p1] over the pile's footprint, where the pile is
  // the whole surface: the terrain is cast only before and after it.
  const Vec3 inv_d = reciprocal(d);  // once for both grids
  double p0 = t_max, p1 = t_max;
  if (!pile.empty() && pile.footprint(o, d, inv_d, t_min, t_max, &p0, &p1) && pile.raycast(o, d, inv_d, p0, p1, &t, &n)) {
    // Material thickness at the hit: the hit is on the pile's surface, so
    // its height stands for the pile's there (one bilinear lookup, not two).
    const Vec3 p = o + t * d;
    *hit = {t, n, p.z - ground_height(p.x, p.y) > 0.02 ? Material::Pile : Material::Ground};
    t_max = t, found = true;
  }
  if (!terrain.empty()) {
    if (p0 > t_min && terrain.raycast(o, d, inv_d, t_min, std::min(p0, t_max), &t, &n)) {
      *hit = {t, n, Material::Ground}, t_max = t, found = true;
    } else if (!found && p1 < t_max && terrain.raycast(o, d, inv_d, std::max(t_min, p1), t_max, &t, &n)) {
      *hit = {t, n, Material::Ground}, t_max = t, found = true;
    }
  }
  if (underground && segment >= 0) {
    Hit h;
    if (tunnel.raycast(o, d, segment, t_max, &h)) *hit = h, found = true;
  }
  return found;
}

bool World::cast_static(const RayContext& ctx, const Vec3& o, const Vec3& d, double t_max, Hit* hit) const {
  return raycast_static(o, d, 0, t_max, ctx.segment, hit);
}

bool World::cast_static(const RayContext& ctx, const Vec3& o, const Vec3& d, double t_min, double t_max,
                        Hit* hit) const {
  return raycast_static(o, d, t_min, t_max, ctx.segment, hit);
}

bool World::cast_static(const RayContext& ctx, const Vec3& o, const Vec3& d, double t_min, double t_max, Hit* hit,
                        int resume, int* straight) const {
  *straight = ctx.segment;
  // The tunnel alone (it has no terrain or pile), as raycast_static() casts it.
  if (underground && ctx.segment >= 0 && terrain.empty() && pile.empty())
    return tunnel.raycast(o, d, ctx.segment, resume, t_max, hit, straight);
  return raycast_static(o, d, t_min, t_max, ctx.segment, hit);
}

double World::fan_slope(const Vec3& o) const {
  if (underground || terrain.empty() || !(o.x > terrain.x0() && o.x < terrain.x1() && o.y > terrain.y0() && o.y < terrain.y1()))
    return std::numeric_limits<double>::infinity();
  return std::max(terrain.max_slope(), pile.empty() ? 0.0 : pile.max_slope());
}

bool World::fan_bounded(const Vec3& o, const Vec3& up) const {
  const double tilt_sin = std::sqrt(std::max(0.0, 1 - up.z * up.z));
  return up.z > 0 && fan_slope(o) * tilt_sin < 0.9 * up.z;
}

double World::static_top(double x, double y, double radius) const {
  if (underground) return std::numeric_limits<double>::infinity();
  const double x0 = x - radius, y0 = y - radius, x1 = x + radius, y1 = y + radius;
  return std::max(terrain.max_height(x0, y0, x1, y1), pile.max_height(x0, y0, x1, y1));
}

double World::fan_extent(const Vec3& o, const Vec3& d, double t_max) const {
  double t = t_max;
  if (d.x > 0) t = std::min(t, (terrain.x1() - o.x) / d.x);
  if (d.x < 0) t = std::min(t, (terrain.x0() - o.x) / d.x);
  if (d.y > 0) t = std::min(t, (terrain.y1() - o.y) / d.y);
  if (d.y < 0) t = std::min(t, (terrain.y0() - o.y) / d.y);
  return std::max(0.0, t);
}

bool World::cast_objects(const RayContext& ctx, const Vec3& o, const Vec3& d, double t_max, Hit* hit) const {
  bool found = false;
  if (std::abs(d.x) + std::abs(d.y) < 1e-9) {
    for (size_t i = 0; i < object_count(); ++i) {
      if (raycast_object(i, o, d, t_max, hit)) t_max = hit->t, found = true;
    }
    return found;
  }
  const int bin = azimuth_bin(fast_atan2(d.y, d.x));
  const double near = ctx.nearest[bin];
  if (t_max * t_max * dot(d, d) < near * near) return false;  // every object of the bin lies beyond t_max
  const double run = std::sqrt(d.x * d.x + d.y * d.y);
  if (d.z > ctx.slope_max[bin] * run || d.z < ctx.slope_min[bin] * run) return false;  // above or below them all
  // The exact test only for objects whose bounding sphere the ray's line
  // meets: |oc|^2 - (oc.d)^2 / |d|^2 <= r^2, multiplied through by |d|^2.
  const double dd = dot(d, d);
  for (uint16_t i : ctx.bins[bin]) {
    const auto& s = object_spheres[i];
    const double cx = s[0] - o.x, cy = s[1] - o.y, cz = s[2] - o.z;
    const double b = cx * d.x + cy * d.y + cz * d.z;
    if ((cx * cx + cy * cy + cz * cz - s[3]) * dd > b * b) continue;
    if (raycast_object(i, o, d, t_max, hit)) t_max = hit->t, found = true;
  }
  return found;
}

void World::fan_objects(const RayContext& ctx, const Vec3& o, const Vec3& along, const Vec3& up, const Vec3& d_low,
                        const Vec3& d_high, std::vector<FanObject>* out) const {
  out->clear();
  const size_t n = object_count();
  if (n == 0) return;
  // Candidates: every object when an end ray is (nearly) vertical, as
  // cast_objects() does for such a ray; else the bins from d_low's to
  // d_high's azimuth the short way round (a fan's azimuth moves
  // monotonically with its elevation: the rays' horizontal parts point at
  // the points of one line, along_xy + tan(e) up_xy).
  thread_local std::vector<uint16_t> candidates;
  candidates.clear();
  const auto vertical = [](const Vec3& d) { return std::abs(d.x) + std::abs(d.y) < 1e-6; };
  if (vertical(d_low) || vertical(d_high)) {
    for (size_t i = 0; i < n; ++i) candidates.push_back(static_cast<uint16_t>(i));
  } else {
    int b0 = azimuth_bin(fast_atan2(d_low.y, d_low.x)), b1 = azimuth_bin(fast_atan2(d_high.y, d_high.x));
    int span = (b1 - b0 + RayContext::kBins) % RayContext::kBins;
    if (span > RayContext::kBins / 2) std::swap(b0, b1), span = RayContext::kBins - span;
    for (int k = 0; k <= span; ++k) {
      const auto& bin = ctx.bins[(b0 + k) % RayContext::kBins];
      candidates.insert(candidates.end(), bin.begin(), bin.end());
    }
    if (span > 0) {
      std::sort(candidates.begin(), candidates.end());
      candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
    }
  }
  // The fan's plane cuts a bounding sphere (centre c, radius r) at signed
  // distance s from it in a disk of radius sqrt(r^2 - s^2) around c's
  // projection (x along, z up); from o the disk spans elevations
  // atan2(z, x) -+ asin(radius / |(x, z)|), or all of them when o lies in it.
  const Vec3 normal = cross(along, up);
  constexpr double kSlack = 1e-6;  // rad, against rounding in the ray directions
  for (uint16_t i : candidates) {
    const auto& sp = object_spheres[i];
    const Vec3 c{sp[0] - o.x, sp[1] - o.y, sp[2] - o.z};
    const double s = dot(c, normal), r2 = sp[3] - s * s;
    if (r2 < 0) continue;
    const double x = dot(c, along), z = dot(c, up), dist2 = x * x + z * z;
    if (dist2 <= r2) {
      out->push_back({i, -M_PI, M_PI});
      continue;
    }
    const double mid = std::atan2(z, x), half = std::asin(std::sqrt(r2 / dist2));
    out->push_back({i, mid - half - kSlack, mid + half + kSlack});
  }
}

bool World::cast_fan_objects(const std::vector<FanObject>& fan, double e, const Vec3& o, const Vec3& d, double t_max,
                             Hit* hit) const {
  bool found = false;
  for (const FanObject& f : fan) {
    if (e < f.e_lo || e > f.e_hi) continue;
    if (raycast_object(f.index, o, d, t_max, hit)) t_max = hit->t, found = true;
  }
  return found;
}

bool World::raycast(const RayContext& ctx, const Vec3& o, const Vec3& d, double t_max, Hit* hit) const {
  const bool found = raycast_static(o, d, 0, t_max, ctx.segment, hit);
  return cast_objects(ctx, o, d, found ? hit->t : t_max, hit) || found;
}

bool World::raycast_all(const Vec3& o, const Vec3& d, double t_max, Hit* hit) const {
  const int segment = underground ? tunnel.locate(o.x, o.y, 0) : -1;
  bool found = raycast_static(o, d, 0, t_max, segment, hit);
  if (found) t_max = hit->t;
  for (size_t i = 0; i < object_count(); ++i) {
    if (raycast_object(i, o, d, t_max, hit)) t_max = hit->t, found = true;
  }
  return found;
}

}  // namespace sensvla::sim
