// Ray-cast RGB cameras (see camera.h).
#include "sim/camera.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "sim/sensors.h"  // camera_mount_pose

namespace sensvla::sim {
namespace {

constexpr double kRange = 400;  // m, how far a camera ray is cast

struct Rgb {
  double r, g, b;
};

Rgb albedo(Material m, bool underground) {
  switch (m) {
    case Material::Ground: return underground ? Rgb{0.33, 0.31, 0.28} : Rgb{0.56, 0.49, 0.38};
    case Material::Pile: return {0.52, 0.41, 0.30};
    case Material::Wall: return {0.40, 0.39, 0.37};
    case Material::DumpTarget: return {0.85, 0.62, 0.08};
    case Material::Rock: return {0.46, 0.45, 0.43};
    default: return {0, 0, 0};
  }
}

// floor() as an integer without the libm call (no SSE4.1 rounding in the
// baseline x86-64 ISA); exact for |x| < 2^63.
inline int64_t ifloor(double x) {
  const auto i = static_cast<int64_t>(x);
  return i - (x < static_cast<double>(i));
}

// Linear [0, 1] -> sRGB-ish 8-bit through a table (no pow per pixel).
const std::vector<uint8_t>& gamma_table() {
  static const std::vector<uint8_t> table = [] {
    std::vector<uint8_t> t(4096);
    for (size_t i = 0; i < t.size(); ++i) t[i] = static_cast<uint8_t>(std::lround(255 * std::pow(i / 4095.0, 1 / 2.2)));
    return t;
  }();
  return table;
}

Rgb sky(const Vec3& d, const Vec3& sun) {
  const double e = clamp(d.z, 0.0, 1.0);
  Rgb c{0.78 - 0.43 * e, 0.82 - 0.27 * e, 0.88 - 0.03 * e};
  if (dot(d, sun) > 0.9990) c = {3.0, 3.0, 2.8};
  return c;
}

// Two doubles as one SSE2 / NEON register (GCC and Clang vector
// extensions), for the spots taken two at a time; comparisons give lane
// masks of all ones or zeros.
typedef double Pair __attribute__((vector_size(16)));
typedef int64_t PairMask __attribute__((vector_size(16)));

inline Pair select(PairMask m, Pair a, Pair b) {
  return reinterpret_cast<Pair>((reinterpret_cast<PairMask>(a) & m) | (reinterpret_cast<PairMask>(b) & ~m));
}
inline Pair sqrt_pair(Pair x) {
#if defined(__SSE2__)
  return _mm_sqrt_pd(x);
#else
  return Pair{std::sqrt(x[0]), std::sqrt(x[1])};
#endif
}

// Two spots, lane by lane, with what shading needs of each per pixel
// worked out once a frame. An odd count is padded with a spot that
// reaches no point (spots_in_view()).
struct LampPair {
  Pair px, py, pz;  // position
  Pair dx, dy, dz;  // unit axis
  Pair cos_half;    // cone half-angle cosine
  Pair reach2;      // its square, or -infinity where it is negative
  Pair ramp;        // 3 / (1 - cos_half): the cone's soft edge
  Pair power;
};

Rgb shade(const World& w, const Hit& h, const Vec3& p, const std::vector<LampPair>& lights) {
  Rgb a = albedo(h.material, w.underground);
  // 25 cm value-noise texture on two axes chosen by the normal.
  const bool vertical = std::abs(h.normal.z) < 0.7;
  const double tex = 0.8 + 0.4 * hash01(ifloor((vertical ? p.z : p.x) * 4), ifloor((vertical ? p.x + p.y : p.y) * 4),
                                        static_cast<uint64_t>(h.material));
  double light;
  if (!w.underground) {
    light = 0.30 * (0.6 + 0.4 * h.normal.z) + 0.95 * std::max(0.0, dot(h.normal, w.sun_dir));
  } else {
    light = 0.01;
    // Two spots at a time (~1.7 % of a tunnel sequence's instructions
    // against one at a time): each lane computes what a single spot's
    // loop did, term for term, and the lit lanes are added in spot order,
    // so the light is the same to the bit.
    for (const LampPair& s : lights) {
      const Pair lx = s.px - p.x, ly = s.py - p.y, lz = s.pz - p.z;
      const Pair r2 = lx * lx + ly * ly + lz * lz, along = -(lx * s.dx + ly * s.dy + lz * s.dz);  // along = axis * r
      // Outside the cone (axis <= cos_half) without the square root or a
      // branch on the sign of along, for the many points a spot does not
      // reach (reach2 is -inf for a cone wider than a half-space).
      const Pair abs_along = reinterpret_cast<Pair>(reinterpret_cast<PairMask>(along) & PairMask{INT64_MAX, INT64_MAX});
      const PairMask reached = ~(along * abs_along <= s.reach2 * r2);
      if (!(reached[0] | reached[1])) continue;
      // Irradiance power * cone * max(0, n.l / r) / (r^2 + 1): one division,
      // inv = 1 / (r (r^2 + 1)), serves it and axis = along / r.
      const Pair inv = 1.0 / (sqrt_pair(r2) * (r2 + 1.0));
      const Pair axis = along * (r2 + 1.0) * inv;
      const PairMask lit = reached & ~(axis <= s.cos_half);
      const Pair x = (axis - s.cos_half) * s.ramp;
      const Pair cone = select(x < 1.0, x, Pair{1.0, 1.0});  // std::min(1.0, x)
      const Pair nl = h.normal.x * lx + h.normal.y * ly + h.normal.z * lz;
      const Pair c = s.power * cone * select(0.0 < nl, nl, Pair{0.0, 0.0}) * inv;  // std::max(0.0, nl)
      if (lit[0]) light += c[0];
      if (lit[1]) light += c[1];
    }
  }
  return {a.r * tex * light, a.g * tex * light, a.b * tex * light};
}

}  // namespace

bool spot_behind_camera(const Spot& s, const Pose& world_from_optical) {
  const Vec3 axis = world_from_optical.R.column(2);
  if (dot(axis, s.position - world_from_optical.t) > 0 || s.cos_half <= 0) return false;
  const double angle = std::acos(clamp(dot(axis, s.direction), -1.0, 1.0));
  return angle >= M_PI_2 + std::acos(s.cos_half);
}

namespace {

std::vector<LampPair> spots_in_view(const std::vector<Spot>& lights, const Pose& world_from_optical) {
  std::vector<Spot> seen;
  for (const Spot& s : lights)
    if (!spot_behind_camera(s, world_from_optical)) seen.push_back(s);
  std::vector<LampPair> out((seen.size() + 1) / 2);
  for (size_t i = 0; i < 2 * out.size(); ++i) {
    LampPair& o = out[i / 2];
    const size_t lane = i % 2;
    if (i == seen.size()) {
      // Padding: no axis (along is 0) and reach2 = +inf, so no point is
      // reached; placed 1000 km up, so r2 is never 0 (inf * 0 would be a NaN).
      o.px[lane] = o.py[lane] = o.dx[lane] = o.dy[lane] = o.dz[lane] = 0, o.pz[lane] = 1e6;
      o.cos_half[lane] = 1, o.reach2[lane] = std::numeric_limits<double>::infinity(), o.ramp[lane] = 0, o.power[lane] = 0;
      continue;
    }
    const Spot& s = seen[i];
    o.px[lane] = s.position.x, o.py[lane] = s.position.y, o.pz[lane] = s.position.z;
    o.dx[lane] = s.direction.x, o.dy[lane] = s.direction.y, o.dz[lane] = s.direction.z;
    o.cos_half[lane] = s.cos_half;
    o.reach2[lane] = s.cos_half >= 0 ? s.cos_half * s.cos_half : -std::numeric_limits<double>::infinity();
    o.ramp[lane] = 3 / (1 - s.cos_half), o.power[lane] = s.power;
  }
  return out;
}

// exp(-dust t) for 0 <= t <= kRange from a table at 1/16 m with linear
// interpolation (relative error below 5e-7 for the densest tunnel dust,
// 0.03 / m; a fraction of an 8-bit level), kept per thread for the last
// dust seen: one exp per pixel was ~1.5 % of a frame.
class Fog {
 public:
  explicit Fog(double dust) {
    thread_local std::vector<double> table;
    thread_local double table_dust = -1;
    if (dust != table_dust) {
      table.resize(static_cast<size_t>(kRange * kPerMetre) + 2);
      for (size_t i = 0; i < table.size(); ++i) table[i] = std::exp(-dust * (static_cast<double>(i) / kPerMetre));
      table_dust = dust;
    }
    table_ = table.data();
    last_ = table.size() - 2;
  }
  double transmission(double t) const {
    const double x = std::min(std::max(0.0, t * kPerMetre), static_cast<double>(last_));
    const auto i = static_cast<size_t>(x);
    return table_[i] + (x - static_cast<double>(i)) * (table_[i + 1] - table_[i]);
  }

 private:
  static constexpr double kPerMetre = 16;
  const double* table_;
  size_t last_;
};

// What both renderers hold for one frame.
struct Frame {
  Frame(const CameraSpec& spec, const Pose& pose, const World& w, const std::vector<Spot>& l, int segment_hint)
      : k(camera_intrinsics(spec)), world_from_optical(pose), world(w), lights(spots_in_view(l, pose)),
        ctx(w.prepare_static(pose.t, segment_hint)),
        haze(w.underground ? Rgb{0.02, 0.02, 0.02} : Rgb{0.74, 0.71, 0.64}),
        gain(spec.gain), noise(spec.noise * spec.gain / 255.0), fog(w.dust) {}

  // World direction of pixel (u, v) (unit).
  Vec3 ray(int u, int v) const { return dirs[static_cast<size_t>(v) * k.width + u]; }
  // Sets dirs from the per-thread optical directions.
  void aim();
  // Light reaching the pixel from the hit (or from the sky / a portal).
  Rgb radiance(bool found, const Hit& hit, const Vec3& d) const {
    if (!found) return world.underground ? Rgb{2.0, 2.0, 1.9} : sky(d, world.sun_dir);  // daylight through a portal
    const Rgb c = shade(world, hit, world_from_optical.t + hit.t * d, lights);
    const double f = fog.transmission(hit.t);
    return {c.r * f + haze.r * (1 - f), c.g * f + haze.g * (1 - f), c.b * f + haze.b * (1 - f)};
  }
  // Sensor noise (mostly luminance, one draw per pixel, as on a Bayer
  // sensor after demosaicing), gain and the tone curve.
  // z: a standard normal draw.
  void expose(const Rgb& c, double z, uint8_t* px) const {
    const double n = noise * z;
    // min/max (not clamp()) compile to branch-free minsd/maxsd, and an int
    // index converts in one instruction where size_t needs a sequence. The
    // three levels are looked up before any byte is stored: a store through
    // uint8_t* may alias anything, which would reload gain and the table.
    const double g = gain;
    const uint8_t* table = gamma;
    // max(0, x) first also maps a NaN to 0, so no radiance indexes outside the table.
    auto level = [&](double x) { return table[static_cast<int>(std::min(std::max(0.0, x * g + n), 1.0) * 4095)]; };
    const uint8_t r = level(c.r), gr = level(c.g), b = level(c.b);
    px[0] = r, px[1] = gr, px[2] = b;
  }

  Intrinsics k;
  Pose world_from_optical;
  const World& world;
  std::vector<LampPair> lights;  // those that can light what this camera sees, two by two
  RayContext ctx;  // for the static cast (segment); objects go by pixel rectangles
  Rgb haze;
  double gain, noise;
  Fog fog;
  const uint8_t* gamma = gamma_table().data();
  const Vec3* dirs = nullptr;     // unit pixel directions in the world, row-major
  const Vec3* optical = nullptr;  // the same in the optical frame
  const double* fan_cos = nullptr;      // per pixel, see Lattice::fan_start()
  const double* inv_fan_cos = nullptr;  // their inverses
};

// Unit directions in the optical frame, and each one's cosine to its
// column's fan horizontal with the inverse (Lattice::fan_cos()); kept per
// thread for the last intrinsics seen (rotation keeps the norm).
struct OpticalRays {
  const Vec3* dirs;
  const double* fan_cos;
  const double* inv_fan_cos;
};
OpticalRays optical_rays(const Intrinsics& k) {
  thread_local std::vector<Vec3> rays;
  thread_local std::vector<double> cosines, inverses;
  thread_local double key[3] = {0, 0, 0};
  if (key[0] != k.width * 100000.0 + k.height || key[1] != k.fx || key[2] != k.fy) {
    const size_t n = static_cast<size_t>(k.width) * k.height;
    rays.resize(n), cosines.resize(n), inverses.resize(n);
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u) {
        const size_t i = static_cast<size_t>(v) * k.width + u;
        rays[i] = normalized({(u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0});
        cosines[i] = std::sqrt(1 - rays[i].y * rays[i].y), inverses[i] = 1 / cosines[i];
      }
    key[0] = k.width * 100000.0 + k.height, key[1] = k.fx, key[2] = k.fy;
  }
  return {rays.data(), cosines.data(), inverses.data()};
}

void Frame::aim() {
  const OpticalRays o = optical_rays(k);
  optical = o.dirs, fan_cos = o.fan_cos, inv_fan_cos = o.inv_fan_cos;
  thread_local std::vector<Vec3> world_dirs;
  world_dirs.resize(static_cast<size_t>(k.width) * k.height);
  for (size_t i = 0; i < world_dirs.size(); ++i) world_dirs[i] = world_from_optical.rotate(optical[i]);
  dirs = world_dirs.data();
}

// The pixel rectangle [u0, u1] x [v0, v1] that an object's bounding sphere
// can cover; only those pixels cast that object. The bounds are the tangent
// planes of the sphere through the camera centre, in x and y separately; a
// sphere reaching behind the image plane covers the whole image.
struct ObjectRect {
  size_t index;
  int u0, u1, v0, v1;
};

std::vector<ObjectRect> object_rects(const Frame& f) {
  const Intrinsics& k = f.k;
  std::vector<ObjectRect> rects;
  const Pose optical_from_world = f.world_from_optical.inverse();
  for (size_t i = 0; i < f.world.object_count(); ++i) {
    Vec3 cw;
    double r;
    f.world.bound_object(i, &cw, &r);
    r += 0.05;  // margin for rounding at the edge
    const Vec3 c = optical_from_world.apply(cw);
    if (c.z + r <= 0) continue;  // wholly behind the camera
    if (c.z - r <= 0.05) {
      rects.push_back({i, 0, k.width - 1, 0, k.height - 1});
      continue;
    }
    // Pixel interval [lo, hi] covered along one axis by a circle of radius r
    // at (a, z) in the plane of that axis and the optical axis.
    auto span = [&](double a, double focal, double centre, int n, int* lo, int* hi) {
      const double dist = std::hypot(a, c.z), half = std::asin(std::min(1.0, r / dist)), mid = std::atan2(a, c.z);
      const double e0 = mid - half, e1 = mid + half;
      const double p0 = e0 <= -M_PI_2 ? -1e9 : centre + focal * std::tan(e0);
      const double p1 = e1 >= M_PI_2 ? 1e9 : centre + focal * std::tan(e1);
      *lo = static_cast<int>(std::max(0.0, std::floor(p0))), *hi = static_cast<int>(std::min(n - 1.0, std::ceil(p1)));
    };
    ObjectRect rect{i, 0, 0, 0, 0};
    span(c.x, k.fx, k.cx, k.width, &rect.u0, &rect.u1);
    span(c.y, k.fy, k.cy, k.height, &rect.v0, &rect.v1);
    if (rect.u0 <= rect.u1 && rect.v0 <= rect.v1) rects.push_back(rect);
  }
  return rects;
}

// The static-scene hit of one pixel, cast or filled in: a Hit (read in
// place by the shading, and written in place by the cast; t, normal and
// material mean nothing where hit is false) with the flag and, for a cast
// pixel underground, its straight-through end in the Hit's tail padding.
// Whether it is known yet lives in a separate byte per pixel
// (Lattice::state_), so a new frame resets 1 byte a pixel, not the sample.
struct StaticSample : Hit {
  bool hit;
  int32_t straight;  // underground, cast pixels: Tunnel::raycast()'s *straight
};
static_assert(sizeof(StaticSample) == sizeof(Hit), "the flag and the segment sit in the Hit's padding");

// Block refinement over the static scene (see render_camera in camera.h).
class Lattice {
 public:
  static constexpr int kBlock = 8;        // pixels per top-level block side
  // Corner agreement, for blocks up to 4 pixels a side: the relative depth
  // a corner may sit off another's tangent plane, and the corners' normals
  // within ~18 deg of each other.
  static constexpr double kPlaneTol = 0.01, kNormalCos = 0.95;
  // The same for the 8-pixel top-level blocks, ten times stricter in depth
  // and within ~6 deg: only near-planar ground fills at that size, as a
  // larger block can hold more detail that all four corners miss. A block
  // that fails costs nothing extra: its 4 x 4 quarters need its casts anyway.
  static constexpr double kTopPlaneTol = 0.001, kTopNormalCos = 0.995;
  static constexpr double kGrazing = 0.02;    // |cos| of the ray to a tangent plane below which it is not trusted
  enum State : uint8_t { Unknown, Cast, Filled };

  Lattice(const Frame& f, std::vector<StaticSample>* samples, std::vector<uint8_t>* state, bool fans)
      : f_(f), s_(*samples), state_(*state) {
    const size_t n = static_cast<size_t>(f.k.width) * f.k.height;
    s_.resize(n);  // every sample is written (cast or filled) before it is read
    state_.assign(n, Unknown);
    // Column u's rays span the plane of e_s(u) = R (x_u, 0, 1) / |.| and
    // the image's up axis e_w = -R y; a ray's distance along that fan's
    // horizontal is t d.e_s = t sqrt(1 + x_u^2) / sqrt(1 + x_u^2 + y_v^2).
    fans_ = fans && f.world.fan_bounded(f.world_from_optical.t, -1.0 * f.world_from_optical.R.column(1));
  }

  int casts() const { return casts_; }

  // Block rows bottom up, and lower corners and sub-blocks first, so that
  // a pixel is cast after the pixels below it that bound it.
  void run() {
    const int w = f_.k.width, h = f_.k.height;
    for (int v0 = (h - 2) / kBlock * kBlock; v0 >= 0; v0 -= kBlock)
      for (int u0 = 0; u0 < w - 1; u0 += kBlock) {
        const int u1 = std::min(u0 + kBlock, w - 1), v1 = std::min(v0 + kBlock, h - 1);
        f_.ctx.segment >= 0 ? block<true>(u0, v0, u1, v1, f_.ctx.segment) : block<false>(u0, v0, u1, v1, -1);
      }
    if (w == 1 || h == 1)
      for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u) f_.ctx.segment >= 0 ? cast<true>(u, v, f_.ctx.segment) : cast<false>(u, v, -1);
  }

 private:
  size_t index(int u, int v) const { return static_cast<size_t>(v) * f_.k.width + u; }

  // kTunnel: the camera is in the tunnel (f_.ctx.segment >= 0), and
  // resume is the segment where this pixel's walk may start
  // (Tunnel::raycast()), from the corners of a block holding it.
  template <bool kTunnel>
  const StaticSample& cast(int u, int v, int resume) {
    const size_t i = index(u, v);
    StaticSample& s = s_[i];
    if (state_[i] == Cast) return s;
    state_[i] = Cast;
    ++casts_;
    const Vec3& o = f_.world_from_optical.t;
    const double t_min = fans_ ? fan_start(u, v) : 0.0;
    if (kTunnel) {
      int straight;
      s.hit = f_.world.cast_static(f_.ctx, o, f_.ray(u, v), t_min, kRange, &s, resume, &straight);
      s.straight = straight;
    } else {
      s.hit = f_.world.cast_static(f_.ctx, o, f_.ray(u, v), t_min, kRange, &s);
    }
    return s;
  }

  // The cosine of pixel (u, v)'s ray to its column's fan horizontal e_s(u),
  // f_.fan_cos: sqrt((1 + x^2) / (1 + x^2 + y^2)) for the optical ray
  // (x, y, 1), which is sqrt(1 - y'^2) for that ray normalised, (x', y',
  // z'); tabled with its inverse, as it is on each cast's critical path.

  // Where pixel (u, v)'s static cast may start: the fan-horizontal reach of
  // the nearest pixel cast below it in its column (within a block), less a
  // margin against rounding; the lower ray's hit, or where it left the
  // terrain or its range when it missed.
  double fan_start(int u, int v) const {
    constexpr double kSlack = 0.05;  // m
    for (int b = v + 1; b <= std::min(f_.k.height - 1, v + kBlock); ++b) {
      const size_t i = index(u, b);
      if (state_[i] != Cast) continue;
      const double t = s_[i].hit ? s_[i].t : f_.world.fan_extent(f_.world_from_optical.t, f_.ray(u, b), kRange);
      return std::max(0.0, t * f_.fan_cos[i] - kSlack) * f_.inv_fan_cos[index(u, v)];
    }
    return 0;
  }

  // Corners (u0, v0), (u1, v0), (u0, v1), (u1, v1), cast bottom first;
  // resume as for cast(), valid for every pixel of the block. A pixel's ray
  // is a positive combination of the corners' (each is (x, y, 1) in the
  // optical frame, x and y within the corners'), so underground the
  // sub-blocks resume where all four corners stopped going straight.
  template <bool kTunnel>
  void block(int u0, int v0, int u1, int v1, int resume) {
    const int us[4] = {u0, u1, u0, u1}, vs[4] = {v0, v0, v1, v1};
    const StaticSample* c[4];
    Vec3 d[4];
    for (int i : {2, 3, 0, 1}) c[i] = &cast<kTunnel>(us[i], vs[i], resume), d[i] = f_.ray(us[i], vs[i]);
    if (u1 - u0 <= 1 && v1 - v0 <= 1) return;  // no pixel inside
    const bool top = u1 - u0 > kBlock / 2 || v1 - v0 > kBlock / 2;
    if (top ? agree(c, d, kTopPlaneTol, kTopNormalCos) : agree(c, d, kPlaneTol, kNormalCos)) return fill(u0, v0, u1, v1, c);
    const int um = (u0 + u1) / 2, vm = (v0 + v1) / 2;
    const int seg = f_.ctx.segment;
    const int r = !kTunnel ? resume
                           : Tunnel::shared_run(seg, Tunnel::shared_run(seg, c[0]->straight, c[1]->straight),
                                                Tunnel::shared_run(seg, c[2]->straight, c[3]->straight));
    if (u1 - u0 <= 1) return block<kTunnel>(u0, vm, u1, v1, r), block<kTunnel>(u0, v0, u1, vm, r);
    if (v1 - v0 <= 1) return block<kTunnel>(u0, v0, um, v1, r), block<kTunnel>(um, v0, u1, v1, r);
    block<kTunnel>(u0, vm, um, v1, r), block<kTunnel>(um, vm, u1, v1, r), block<kTunnel>(u0, v0, um, vm, r),
        block<kTunnel>(um, v0, u1, vm, r);
  }

  // Whether the block's pixels may be filled from its corners: all four
  // miss, or all four hit one material on one smooth surface (each corner
  // on every other corner's tangent plane within plane_tol of its depth,
  // and every two corners' normals at a cosine of at least normal_cos).
  // Corner j lies on corner i's tangent plane at depth t_i own_i / c_ij
  // (own_i = n_i.d_i, c_ij = n_i.d_j, both below -kGrazing), so the test
  // |t_i own_i / c_ij - t_j| > tol t_j is made without dividing, times |c_ij|.
  static bool agree(const StaticSample* const c[4], const Vec3 d[4], double plane_tol, double normal_cos) {
    const int hits = c[0]->hit + c[1]->hit + c[2]->hit + c[3]->hit;
    if (hits == 0) return true;
    if (hits < 4) return false;
    for (int i = 0; i < 4; ++i) {
      // A hit at t = 0 (the camera on or in a surface) has no plane to fill from.
      if (c[i]->material != c[0]->material || !(c[i]->t > 0)) return false;
      const double own = dot(c[i]->normal, d[i]);
      if (own > -kGrazing) return false;
      const double ti_own = c[i]->t * own;
      for (int j = 0; j < 4; ++j) {
        if (j == i) continue;
        if (dot(c[i]->normal, c[j]->normal) < normal_cos) return false;
        const double cj = dot(c[i]->normal, d[j]);
        if (cj > -kGrazing) return false;
        if (std::abs(ti_own - c[j]->t * cj) > -plane_tol * c[j]->t * cj) return false;
      }
    }
    return true;
  }

  // Pixels of the block not yet known. Depth: along each pixel's own ray,
  // the bilinear blend of the corners' tangent planes taken as inverse
  // depths, 1/t = sum_i w_i n_i.d / (t_i own_i); that is one dot product
  // with the blend m = sum_i w_i n_i / (t_i own_i), and one division, a
  // pixel (the corners agree to kPlaneTol or better, so this differs from
  // blending the depths themselves by less than kPlaneTol^2). Normal: the
  // blend of the corners' normals.
  void fill(int u0, int v0, int u1, int v1, const StaticSample* const c[4]) {
    const bool hit = c[0]->hit;
    const Material material = c[0]->material;
    Vec3 m[4];
    if (hit)
      for (int i = 0; i < 4; ++i) m[i] = (1.0 / (c[i]->t * dot(c[i]->normal, f_.ray(i & 1 ? u1 : u0, i & 2 ? v1 : v0)))) * c[i]->normal;
    const double su = 1.0 / std::max(1, u1 - u0), sv = 1.0 / std::max(1, v1 - v0);
    // The loops read the buffers through locals: a store through the
    // state's uint8_t* may alias anything, so member pointers and the
    // width would be reloaded for every pixel.
    uint8_t* const state = state_.data();
    StaticSample* const samples = s_.data();
    const Vec3* const rays = f_.dirs;
    const size_t width = f_.k.width;
    for (int v = v0; v <= v1; ++v) {
      const size_t row = v * width;
      if (!hit) {
        for (size_t i = row + u0; i <= row + u1; ++i) {
          if (state[i] != Unknown) continue;
          state[i] = Filled;
          StaticSample& s = samples[i];
          s.hit = false, s.t = 0, s.normal = {}, s.material = Material::None;
        }
        continue;
      }
      const double b = (v - v0) * sv;
      // Left and right edges of this row, blended along v.
      const Vec3 ml = (1 - b) * m[0] + b * m[2], mr = (1 - b) * m[1] + b * m[3];
      const Vec3 nl = (1 - b) * c[0]->normal + b * c[2]->normal, nr = (1 - b) * c[1]->normal + b * c[3]->normal;
      for (int u = u0; u <= u1; ++u) {
        const size_t i = row + u;
        if (state[i] != Unknown) continue;
        state[i] = Filled;
        StaticSample& s = samples[i];
        s.hit = true;
        const double a = (u - u0) * su;
        const Vec3 mp = (1 - a) * ml + a * mr;
        s.t = 1.0 / dot(mp, rays[i]);
        s.normal = normalized((1 - a) * nl + a * nr);
        s.material = material;
      }
    }
  }

  const Frame& f_;
  std::vector<StaticSample>& s_;
  std::vector<uint8_t>& state_;
  bool fans_ = false;
  int casts_ = 0;
};

}  // namespace

Intrinsics camera_intrinsics(const CameraSpec& spec) {
  Intrinsics k;
  k.width = spec.width, k.height = spec.height;
  k.fx = k.fy = 0.5 * spec.width / std::tan(0.5 * spec.hfov_deg * M_PI / 180);
  k.cx = 0.5 * (spec.width - 1), k.cy = 0.5 * (spec.height - 1);
  return k;
}

void CameraLabels::reset(int w, int h) {
  width = w, height = h;
  cls.assign(static_cast<size_t>(w) * h, 0);
  depth.assign(cls.size(), 0.0f);
}

namespace {

// Pixel i's label from the hit it was shaded with; optical: its unit ray
// in the optical frame, whose z turns range into depth.
inline void put_label(CameraLabels* l, size_t i, bool found, const Hit& hit, const Vec3& optical) {
  if (!found) return;
  l->cls[i] = static_cast<uint8_t>(hit.material);
  l->depth[i] = static_cast<float>(hit.t * optical.z);
}

}  // namespace

void render_camera_exact(const CameraSpec& spec, const Pose& world_from_optical, const World& world,
                         const std::vector<Spot>& lights, int segment_hint, Rng& rng, std::vector<uint8_t>* rgb,
                         CameraLabels* labels) {
  Frame f(spec, world_from_optical, world, lights, segment_hint);
  f.aim();
  rgb->resize(static_cast<size_t>(f.k.width) * f.k.height * 3);
  if (labels) labels->reset(f.k.width, f.k.height);
  const RayContext ctx = world.prepare(world_from_optical.t, kRange, segment_hint);  // with the object bins
  for (int v = 0; v < f.k.height; ++v) {
    for (int u = 0; u < f.k.width; ++u) {
      const Vec3 d = f.ray(u, v);
      Hit hit;
      const bool found = world.raycast(ctx, world_from_optical.t, d, kRange, &hit);
      const size_t i = static_cast<size_t>(v) * f.k.width + u;
      if (labels) put_label(labels, i, found, hit, f.optical[i]);
      f.expose(f.radiance(found, hit, d), rng.bounded_normal(), rgb->data() + (static_cast<size_t>(v) * f.k.width + u) * 3);
    }
  }
}

void render_camera(const CameraSpec& spec, const Pose& world_from_optical, const World& world,
                   const std::vector<Spot>& lights, int segment_hint, Rng& rng, std::vector<uint8_t>* rgb,
                   int* static_casts, bool fans, CameraLabels* labels) {
  Frame f(spec, world_from_optical, world, lights, segment_hint);
  f.aim();
  rgb->resize(static_cast<size_t>(f.k.width) * f.k.height * 3);
  if (labels) labels->reset(f.k.width, f.k.height);
  thread_local std::vector<StaticSample> samples;
  thread_local std::vector<uint8_t> state;
  Lattice lattice(f, &samples, &state, fans);
  lattice.run();
  if (static_casts) *static_casts = lattice.casts();
  // Objects, each over its pixel rectangle, in index order (as cast_objects()
  // takes them), each cast only up to the nearest hit so far.
  const size_t n = static_cast<size_t>(f.k.width) * f.k.height;
  thread_local std::vector<Hit> object_hits;
  thread_local std::vector<uint8_t> object_found;
  object_hits.resize(n);
  object_found.assign(n, 0);
  // A rectangle bounds the projection of the object's bounding sphere; per
  // pixel, the exact test runs only where the ray's line meets the sphere
  // (World::object_spheres, as cast_objects() tests it).
  const Vec3& o = world_from_optical.t;
  for (const ObjectRect& r : object_rects(f)) {
    const auto& sp = world.object_spheres[r.index];
    const double cx = sp[0] - o.x, cy = sp[1] - o.y, cz = sp[2] - o.z, c2 = cx * cx + cy * cy + cz * cz - sp[3];
    for (int v = r.v0; v <= r.v1; ++v) {
      for (int u = r.u0; u <= r.u1; ++u) {
        const size_t i = static_cast<size_t>(v) * f.k.width + u;
        const Vec3 d = f.ray(u, v);  // unit
        const double b = cx * d.x + cy * d.y + cz * d.z;
        if (c2 > b * b) continue;
        const double t_max = object_found[i] ? object_hits[i].t : samples[i].hit ? samples[i].t : kRange;
        if (world.raycast_object(r.index, o, d, t_max, &object_hits[i])) object_found[i] = 1;
      }
    }
  }
  // The noise, one draw per pixel in pixel order (as render_camera_exact()
  // draws it), made in one batch.
  thread_local std::vector<double> draws;
  draws.resize(n);
  rng.bounded_normals(draws.data(), n);
  // In pixel order, through locals (the stores through uint8_t* may alias
  // the vectors' members).
  const StaticSample* const static_hits = samples.data();
  const Hit* const hits = object_hits.data();
  const uint8_t* const found = object_found.data();
  const double* const z = draws.data();
  uint8_t* const out = rgb->data();
  for (size_t i = 0; i < n; ++i) {
    const StaticSample& s = static_hits[i];
    const bool object = found[i];
    const Hit& hit = object ? hits[i] : static_cast<const Hit&>(s);
    f.expose(f.radiance(object || s.hit, hit, f.dirs[i]), z[i], out + i * 3);
  }
  if (labels)  // a pass of its own, so the shading loop above is the same code with or without labels
    for (size_t i = 0; i < n; ++i) {
      const bool object = found[i];
      put_label(labels, i, object || static_hits[i].hit, object ? hits[i] : static_cast<const Hit&>(static_hits[i]),
                f.optical[i]);
    }
}

std::vector<CameraView> camera_check_views(const World& w, double start_x, double start_y, double start_yaw) {
  std::vector<CameraView> views;
  for (int k = 0; k < 8; ++k) {
    CameraView v;
    v.spec = demo_preset().camera_front;
    v.spec.noise = 0;
    const double yaw = start_yaw + (w.underground ? (k % 2) * M_PI + 0.05 * k : k * M_PI / 4);
    const Pose base{rot_z(yaw), {start_x, start_y, w.surface_height(start_x, start_y)}};
    v.world_from_optical = base * camera_mount_pose(v.spec.mount);
    if (w.underground) v.lights.push_back({base.apply({0, 0, 3.1}), base.rotate(normalized({1, 0, -0.15})), std::cos(0.75), 12});
    views.push_back(v);
  }
  return views;
}

ImageDifference image_difference(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b, int threshold) {
  ImageDifference r;
  const size_t pixels = std::min(a.size(), b.size()) / 3;
  if (pixels == 0) return r;
  long above = 0;
  double sum = 0;
  for (size_t i = 0; i < 3 * pixels; i += 3) {
    int m = 0;
    for (int c = 0; c < 3; ++c) m = std::max(m, std::abs(int(a[i + c]) - int(b[i + c])));
    sum += m, above += m > threshold;
  }
  r.mean = sum / pixels, r.share_above = double(above) / pixels;
  return r;
}

}  // namespace sensvla::sim
