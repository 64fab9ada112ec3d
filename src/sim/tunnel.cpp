// Tunnel geometry in local corridor coordinates. A segment is the slab
// between two mitre planes; inside it the walls are the planes u = +-w, the
// floor z = 0 and the ceiling the parabolic arch z = h - arch u^2, all
// intersected in closed form. A ray that leaves through a mitre plane
// continues in the neighbouring segment; one that leaves past either end of
// the tunnel escapes through the portal (no return).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <utility>

#include "sim/world.h"

namespace sensvla::sim {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

// What a walk computes per segment from the ray's origin alone (its offset
// across the segment and along both mitre normals), kept per thread for the
// last origin and tunnel seen: a camera frame's rays share one origin, a
// lidar column's beams another, and each ray crosses several segments.
// Entries are valid while their stamp is the cache's.
struct OriginTerms {
  uint64_t stamp = 0;
  double u0 = 0, om_end = 0, om_start = 0;
};
struct OriginCache {
  uint64_t tunnel = 0, stamp = 0;
  double x = kInf, y = kInf, z = kInf;
  std::vector<OriginTerms> terms;
};

std::atomic<uint64_t> next_tunnel_id{1};
}  // namespace

void Tunnel::build(const std::vector<double>& xs, const std::vector<double>& ys, const std::vector<double>& half_widths,
                   const std::vector<double>& heights, double arch) {
  segments_.clear();
  branches_.clear();
  id_ = next_tunnel_id.fetch_add(1);
  const size_t n = xs.size();
  double s = 0;
  for (size_t i = 0; i + 1 < n; ++i) {
    TunnelSegment g;
    g.ax = xs[i], g.ay = ys[i];
    const double dx = xs[i + 1] - xs[i], dy = ys[i + 1] - ys[i];
    g.length = std::hypot(dx, dy);
    g.ex = dx / g.length, g.ey = dy / g.length;
    g.s_start = s;
    g.half_width = half_widths[i], g.height = heights[i], g.arch = arch;
    s += g.length;
    segments_.push_back(g);
  }
  for (size_t i = 0; i < segments_.size(); ++i) {
    auto& g = segments_[i];
    const auto& prev = segments_[i > 0 ? i - 1 : i];
    const auto& next = segments_[i + 1 < segments_.size() ? i + 1 : i];
    double mx = prev.ex + g.ex, my = prev.ey + g.ey, m = std::hypot(mx, my);
    g.max_ = mx / m, g.may = my / m;
    mx = g.ex + next.ex, my = g.ey + next.ey, m = std::hypot(mx, my);
    g.mbx = mx / m, g.mby = my / m;
    g.mitre_a = g.ax * g.max_ + g.ay * g.may;
    g.mitre_b = (g.ax + g.ex * g.length) * g.mbx + (g.ay + g.ey * g.length) * g.mby;
  }
}

void Tunnel::add_branch(int segment, int side, double width, double length, double height) {
  const TunnelSegment& g = segments_[segment];
  TunnelBranch b;
  b.segment = segment, b.side = side;
  b.half_width = 0.5 * width, b.length = length, b.height = height;
  const double s_mid = 0.5 * g.length;
  b.s0 = g.s_start + s_mid - b.half_width, b.s1 = g.s_start + s_mid + b.half_width;  // arc length
  const double nx = -g.ey * side, ny = g.ex * side;
  b.ox = g.ax + g.ex * s_mid + nx * g.half_width;
  b.oy = g.ay + g.ey * s_mid + ny * g.half_width;
  b.ex = nx, b.ey = ny;
  const int id = static_cast<int>(branches_.size());
  branches_.push_back(b);
  // The opening may span several short segments.
  for (auto& seg : segments_) {
    if (seg.s_start < b.s1 && seg.s_start + seg.length > b.s0) seg.branch = id;
  }
}

double Tunnel::length() const {
  return segments_.empty() ? 0 : segments_.back().s_start + segments_.back().length;
}

int Tunnel::locate(double x, double y, int hint) const {
  const int n = static_cast<int>(segments_.size());
  if (n == 0) return -1;
  int i = std::clamp(hint, 0, n - 1);
  for (int step = 0; step <= n; ++step) {
    const TunnelSegment& g = segments_[i];
    const double bx = g.ax + g.ex * g.length, by = g.ay + g.ey * g.length;
    if ((x - g.ax) * g.max_ + (y - g.ay) * g.may < 0) {
      if (--i < 0) return -1;
    } else if ((x - bx) * g.mbx + (y - by) * g.mby >= 0) {
      if (++i >= n) return -1;
    } else {
      return i;
    }
  }
  return -1;
}

void Tunnel::to_centreline(double x, double y, int segment, double* s, double* u) const {
  const TunnelSegment& g = segments_[segment];
  const double px = x - g.ax, py = y - g.ay;
  *s = g.s_start + px * g.ex + py * g.ey;
  *u = -px * g.ey + py * g.ex;
}

void Tunnel::at_arclength(double s, double* x, double* y, double* tx, double* ty) const {
  auto it = std::upper_bound(segments_.begin(), segments_.end(), s,
                             [](double v, const TunnelSegment& g) { return v < g.s_start; });
  const TunnelSegment& g = it == segments_.begin() ? segments_.front() : *(it - 1);
  const double ls = s - g.s_start;
  *x = g.ax + g.ex * ls, *y = g.ay + g.ey * ls, *tx = g.ex, *ty = g.ey;
}

bool Tunnel::inside(double x, double y, int hint, double margin) const {
  const int i = locate(x, y, hint);
  if (i < 0) return false;
  double s, u;
  to_centreline(x, y, i, &s, &u);
  return std::abs(u) < segments_[i].half_width - margin;
}

bool Tunnel::raycast(const Vec3& o, const Vec3& d, int segment, double t_max, Hit* hit) const {
  int straight;
  return walk(o, d, segment, segment, t_max, true, hit, &straight);
}

bool Tunnel::raycast(const Vec3& o, const Vec3& d, int segment, int resume, double t_max, Hit* hit,
                     int* straight) const {
  return walk(o, d, segment, resume, t_max, true, hit, straight);
}

bool Tunnel::raycast_reference(const Vec3& o, const Vec3& d, int segment, double t_max, Hit* hit) const {
  int straight;
  return walk(o, d, segment, segment, t_max, false, hit, &straight);
}

bool Tunnel::walk(const Vec3& o, const Vec3& d, int segment, int resume, double t_max, bool pass_through, Hit* hit,
                  int* straight) const {
  int i = segment;
  double t_cur = 0;
  const int n = static_cast<int>(segments_.size());
  // The floor is z = 0 in every segment: one division per ray, not per segment.
  const double t_floor = d.z < 0 ? -o.z / d.z : kInf;
  thread_local OriginCache cache;
  if (cache.tunnel != id_ || cache.x != o.x || cache.y != o.y || cache.z != o.z) {
    cache.tunnel = id_, cache.x = o.x, cache.y = o.y, cache.z = o.z;
    ++cache.stamp;
    if (cache.terms.size() != segments_.size()) cache.terms.assign(segments_.size(), {});
  }
  auto terms = [&](int k) -> const OriginTerms& {
    const TunnelSegment& g = segments_[k];
    OriginTerms& ot = cache.terms[k];
    if (ot.stamp != cache.stamp) {
      const double px = o.x - g.ax, py = o.y - g.ay;
      ot = {cache.stamp, -px * g.ey + py * g.ex, o.x * g.mbx + o.y * g.mby, o.x * g.max_ + o.y * g.may};
    }
    return ot;
  };
  // Resumed: enter segment `resume` where the ray crosses the mitre it
  // shares with the segment before it along the ray's way, by the same
  // expression the straight pass through that segment evaluates.
  if (resume != segment && resume >= -1 && resume <= n) {
    const int before = resume > segment ? resume - 1 : resume + 1;
    const TunnelSegment& g = segments_[before];
    const OriginTerms& ot = terms(before);
    const double t_exit = resume > segment ? (g.mitre_b - ot.om_end) / (d.x * g.mbx + d.y * g.mby)
                                           : (g.mitre_a - ot.om_start) / (d.x * g.max_ + d.y * g.may);
    if (t_exit > t_max) return *straight = before, false;
    t_cur = std::max(0.0, t_exit);
    i = resume;
  }
  *straight = i;
  for (int guard = 0; i >= 0 && i < n && guard < 4 * n; ++guard) {
    const TunnelSegment& g = segments_[i];
    const OriginTerms& ot = terms(i);
    const double u0 = ot.u0, du = -d.x * g.ey + d.y * g.ex;
    // Along the segment (s0 + ds t): only a step face and a branch opening need it.
    auto along = [&] {
      const double px = o.x - g.ax, py = o.y - g.ay;
      return std::pair<double, double>{px * g.ex + py * g.ey, d.x * g.ex + d.y * g.ey};
    };
    const double w = g.half_width;
    const double u_cur = u0 + du * t_cur, z_cur = o.z + d.z * t_cur;
    // Entered through a joint into a narrower or lower segment: the step face.
    if (std::abs(u_cur) >= w || z_cur >= g.height - g.arch * u_cur * u_cur) {
      if (t_cur > t_max) return false;
      const double ds = along().second;
      *hit = {t_cur, normalized({-g.ex * (ds > 0 ? 1 : -1), -g.ey * (ds > 0 ? 1 : -1), 0}), Material::Wall};
      return true;
    }
    const double dm_end = d.x * g.mbx + d.y * g.mby, dm_start = d.x * g.max_ + d.y * g.may;
    // The origin's offsets along the mitre normals; the planes' constants are the segment's.
    const double om_end = ot.om_end, om_start = ot.om_start;
    // Straight through: the corridor's cross-section (|u| < w, 0 < z <
    // height - arch u^2) is convex, so a ray inside it where it entered the
    // segment and where it leaves through a mitre is inside in between, and
    // the walls, floor and arch need not be solved (one division, not five).
    if (pass_through) {
      double t_exit = kInf;
      int next = 0;
      if (dm_end > 1e-12) t_exit = (g.mitre_b - om_end) / dm_end, next = 1;
      if (dm_start < -1e-12) {
        const double ts = (g.mitre_a - om_start) / dm_start;
        if (ts < t_exit) t_exit = ts, next = -1;
      }
      if (next != 0) {
        const double ue = u0 + du * t_exit, ze = o.z + d.z * t_exit;
        if (std::abs(ue) < w && ze > 0 && ze < g.height - g.arch * ue * ue) {
          if (t_exit > t_max) return false;
          t_cur = std::max(t_cur, t_exit);
          i += next;
          if (*straight == i - next) *straight = i;
          continue;
        }
      }
    }
    double best = kInf;
    int what = 0;  // 1 wall, 2 floor, 3 ceiling, 4 next segment, 5 previous segment
    int side = 0;
    if (du > 1e-12) best = (w - u0) / du, what = 1, side = 1;
    if (du < -1e-12) best = (-w - u0) / du, what = 1, side = -1;
    if (t_floor < best) best = t_floor, what = 2;
    {
      const double A = g.arch * du * du, B = d.z + 2 * g.arch * u0 * du, C = o.z - g.height + g.arch * u0 * u0;
      double tc = kInf;
      if (A < 1e-14) {
        if (B > 0) tc = -C / B;
      } else {
        const double disc = B * B - 4 * A * C;
        if (disc >= 0) tc = (-B + std::sqrt(disc)) / (2 * A);
      }
      if (tc > t_cur && tc < best) best = tc, what = 3;
    }
    if (dm_end > 1e-12) {
      const double te = (g.mitre_b - om_end) / dm_end;
      if (te < best) best = te, what = 4;
    }
    if (dm_start < -1e-12) {
      const double ts = (g.mitre_a - om_start) / dm_start;
      if (ts < best) best = ts, what = 5;
    }
    if (best > t_max) return false;
    if (what == 4 || what == 5) {
      t_cur = std::max(t_cur, best);
      i += what == 4 ? 1 : -1;
      continue;  // past either end: out through the portal
    }
    const double nx = -g.ey, ny = g.ex;  // left normal
    if (what == 1) {
      if (g.branch >= 0) {
        const TunnelBranch& b = branches_[g.branch];
        const auto [s0, ds] = along();
        const double sh = g.s_start + s0 + ds * best, zh = o.z + d.z * best;
        if (b.side == side && sh > b.s0 && sh < b.s1 && zh < b.height) return raycast_branch(b, o, d, best, t_max, hit);
      }
      *hit = {best, {-side * nx, -side * ny, 0}, Material::Wall};
    } else if (what == 2) {
      *hit = {best, {0, 0, 1}, Material::Ground};
    } else {
      const double u = u0 + du * best;
      *hit = {best, normalized({-2 * g.arch * u * nx, -2 * g.arch * u * ny, -1}), Material::Wall};
    }
    return true;
  }
  return false;
}

bool Tunnel::raycast_branch(const TunnelBranch& b, const Vec3& o, const Vec3& d, double t_in, double t_max,
                            Hit* hit) const {
  const double nbx = -b.ey, nby = b.ex;
  const double s0 = (o.x - b.ox) * b.ex + (o.y - b.oy) * b.ey, ds = d.x * b.ex + d.y * b.ey;
  const double u0 = (o.x - b.ox) * nbx + (o.y - b.oy) * nby, du = d.x * nbx + d.y * nby;
  double best = kInf;
  Vec3 n;
  Material m = Material::Wall;
  auto take = [&](double t, Vec3 normal, Material mat) {
    if (t >= t_in && t < best) best = t, n = normal, m = mat;
  };
  if (ds > 1e-12) take((b.length - s0) / ds, {-b.ex, -b.ey, 0}, Material::Wall);
  if (ds < -1e-12) take((0 - s0) / ds, {b.ex, b.ey, 0}, Material::Wall);  // back out: seen as the far wall
  if (du > 1e-12) take((b.half_width - u0) / du, {-nbx, -nby, 0}, Material::Wall);
  if (du < -1e-12) take((-b.half_width - u0) / du, {nbx, nby, 0}, Material::Wall);
  if (d.z < 0) take(-o.z / d.z, {0, 0, 1}, Material::Ground);
  if (d.z > 0) take((b.height - o.z) / d.z, {0, 0, -1}, Material::Wall);
  if (best > t_max) return false;
  *hit = {best, n, m};
  return true;
}

}  // namespace sensvla::sim
