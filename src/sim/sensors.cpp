// Lidar, camera and IMU models (see sensors.h). The lidar and the cameras
// share World::raycast; shading is Lambertian with per-material albedo,
// a procedural texture, sun + sky light or headlights, and dust as
// exponential fog.
#include "sim/sensors.h"

#include <algorithm>
#include <cmath>

namespace sensvla::sim {
namespace {

constexpr double kGravity = 9.80665;

// Optical (x right, y down, z forward) -> body (x forward, y left, z up).
Mat3 optical_to_body() {
  Mat3 r;
  r.m[0][0] = 0, r.m[0][1] = 0, r.m[0][2] = 1;
  r.m[1][0] = -1, r.m[1][1] = 0, r.m[1][2] = 0;
  r.m[2][0] = 0, r.m[2][1] = -1, r.m[2][2] = 0;
  return r;
}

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

Rgb shade(const World& w, const Hit& h, const Vec3& p, const Vec3& d, const std::vector<Spot>& lights) {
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
    for (const Spot& s : lights) {
      const Vec3 l = s.position - p;
      const double r2 = dot(l, l), along = -dot(l, s.direction);  // along = axis * r
      // Outside the cone (axis <= cos_half) without the square root, for the
      // many points a spot does not reach.
      if (s.cos_half >= 0 && (along <= 0 || along * along <= s.cos_half * s.cos_half * r2)) continue;
      const double r = std::sqrt(r2);
      const Vec3 ln = (1.0 / r) * l;
      const double axis = along / r;
      if (axis <= s.cos_half) continue;
      const double cone = std::min(1.0, (axis - s.cos_half) / (1 - s.cos_half) * 3);
      light += s.power * cone * std::max(0.0, dot(h.normal, ln)) / (r2 + 1.0);
    }
  }
  (void)d;
  return {a.r * tex * light, a.g * tex * light, a.b * tex * light};
}

}  // namespace

Pose mount_pose(const Mount& m) { return {rot_z(m.yaw) * rot_y(m.pitch), m.xyz}; }

Pose camera_mount_pose(const Mount& m) { return {rot_z(m.yaw) * rot_y(m.pitch) * optical_to_body(), m.xyz}; }

double lidar_elevation(const LidarSpec& spec, int ring) {
  const double lo = spec.vfov_min_deg * M_PI / 180, hi = spec.vfov_max_deg * M_PI / 180;
  return spec.channels > 1 ? lo + (hi - lo) * ring / (spec.channels - 1) : 0.5 * (lo + hi);
}

double lidar_azimuth(const LidarSpec& spec, int column) { return 2 * M_PI * column / spec.columns; }

void lidar_sweep(const LidarSpec& spec, const World& world, const std::function<Pose(double)>& pose_at,
                 int segment_hint, Rng& rng, std::vector<LidarPoint>* out) {
  out->clear();
  const double period = 1.0 / spec.rate_hz;
  std::vector<double> ce(spec.channels), se(spec.channels);
  for (int r = 0; r < spec.channels; ++r) ce[r] = std::cos(lidar_elevation(spec, r)), se[r] = std::sin(lidar_elevation(spec, r));
  const Pose start = pose_at(0);
  const RayContext ctx = world.prepare(start.t, spec.max_range, segment_hint);
  for (int c = 0; c < spec.columns; ++c) {
    const double tc = period * c / spec.columns;
    const Pose pose = pose_at(tc);
    const double ca = std::cos(lidar_azimuth(spec, c)), sa = std::sin(lidar_azimuth(spec, c));
    for (int r = 0; r < spec.channels; ++r) {
      const Vec3 ds{ce[r] * ca, ce[r] * sa, se[r]};
      const Vec3 dw = pose.rotate(ds);
      Hit hit;
      if (!world.raycast(ctx, pose.t, dw, spec.max_range, &hit) || hit.t < spec.min_range) continue;
      // Returns fade with range and grazing incidence before they vanish.
      const double cos_inc = std::abs(dot(hit.normal, dw));
      const double strength = reflectivity(hit.material) * cos_inc;
      const double frac = hit.t / spec.max_range;
      if (rng.chance(spec.dropout + 0.15 * frac * frac * frac + (strength < 0.03 ? 0.5 : 0.0))) continue;
      const double range = hit.t + spec.range_noise * rng.fast_normal();
      const double intensity = clamp(255 * strength * (1 + 0.05 * rng.fast_normal()), 0.0, 255.0);
      out->push_back({static_cast<float>(range * ds.x), static_cast<float>(range * ds.y),
                      static_cast<float>(range * ds.z), static_cast<float>(intensity), static_cast<float>(tc),
                      static_cast<uint16_t>(r)});
    }
  }
}

Intrinsics camera_intrinsics(const CameraSpec& spec) {
  Intrinsics k;
  k.width = spec.width, k.height = spec.height;
  k.fx = k.fy = 0.5 * spec.width / std::tan(0.5 * spec.hfov_deg * M_PI / 180);
  k.cx = 0.5 * (spec.width - 1), k.cy = 0.5 * (spec.height - 1);
  return k;
}

void render_camera(const CameraSpec& spec, const Pose& world_from_optical, const World& world,
                   const std::vector<Spot>& lights, int segment_hint, Rng& rng, std::vector<uint8_t>* rgb) {
  const Intrinsics k = camera_intrinsics(spec);
  rgb->resize(static_cast<size_t>(k.width) * k.height * 3);
  const RayContext ctx = world.prepare(world_from_optical.t, 300, segment_hint);
  const auto& gamma = gamma_table();
  const Rgb haze = world.underground ? Rgb{0.02, 0.02, 0.02} : Rgb{0.74, 0.71, 0.64};
  const double noise = spec.noise * spec.gain / 255.0;
  // Unit directions in the optical frame, rotated per pixel (rotation keeps
  // the norm); kept per thread for the last intrinsics seen.
  thread_local std::vector<Vec3> rays;
  thread_local double ray_key[3] = {0, 0, 0};
  if (ray_key[0] != k.width * 100000.0 + k.height || ray_key[1] != k.fx || ray_key[2] != k.fy) {
    rays.resize(static_cast<size_t>(k.width) * k.height);
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u)
        rays[static_cast<size_t>(v) * k.width + u] = normalized({(u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0});
    ray_key[0] = k.width * 100000.0 + k.height, ray_key[1] = k.fx, ray_key[2] = k.fy;
  }
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const Vec3 d = world_from_optical.rotate(rays[static_cast<size_t>(v) * k.width + u]);
      Hit hit;
      Rgb c;
      if (world.raycast(ctx, world_from_optical.t, d, 400, &hit)) {
        c = shade(world, hit, world_from_optical.t + hit.t * d, d, lights);
        const double f = std::exp(-world.dust * hit.t);
        c = {c.r * f + haze.r * (1 - f), c.g * f + haze.g * (1 - f), c.b * f + haze.b * (1 - f)};
      } else {
        c = world.underground ? Rgb{2.0, 2.0, 1.9} : sky(d, world.sun_dir);  // daylight through a portal
      }
      uint8_t* px = rgb->data() + (static_cast<size_t>(v) * k.width + u) * 3;
      // Sensor noise: mostly luminance (one draw per pixel), as on a Bayer
      // sensor after demosaicing.
      const double ch[3] = {c.r, c.g, c.b}, n = noise * rng.fast_normal();
      for (int i = 0; i < 3; ++i) {
        const double x = clamp(ch[i] * spec.gain + n, 0.0, 1.0);
        px[i] = gamma[static_cast<size_t>(x * 4095)];
      }
    }
  }
}

ImuBias ImuBias::draw(const ImuSpec& spec, Rng& rng) {
  ImuBias b;
  b.accel = {spec.accel_bias * rng.normal(), spec.accel_bias * rng.normal(), spec.accel_bias * rng.normal()};
  b.gyro = {spec.gyro_bias * rng.normal(), spec.gyro_bias * rng.normal(), spec.gyro_bias * rng.normal()};
  return b;
}

ImuReading imu_read(const ImuSpec& spec, const Pose& p0, const Pose& p1, const Pose& p2, double h, double speed,
                    double t, const ImuBias& bias, Rng& rng) {
  const Vec3 a_world = (1.0 / (h * h)) * (p2.t - 2.0 * p1.t + p0.t);
  const Mat3 rt = p2.R.transposed();
  ImuReading r;
  r.accel = rt * (a_world + Vec3{0, 0, kGravity});
  // Body rate from the relative rotation over the last interval.
  const Mat3 dr = p1.R.transposed() * p2.R;
  r.gyro = (0.5 / h) * Vec3{dr.m[2][1] - dr.m[1][2], dr.m[0][2] - dr.m[2][0], dr.m[1][0] - dr.m[0][1]};
  // Engine vibration: mostly vertical, stronger and faster under load.
  const double load = std::min(1.0, std::abs(speed) / 3.0);
  const double vib = spec.vibration * (1 + 0.8 * load) * std::sin(2 * M_PI * spec.engine_hz * (1 + 0.3 * load) * t);
  r.accel = r.accel + Vec3{0.3 * vib, 0.2 * vib, vib} + bias.accel +
            Vec3{spec.accel_noise * rng.fast_normal(), spec.accel_noise * rng.fast_normal(), spec.accel_noise * rng.fast_normal()};
  r.gyro = r.gyro + Vec3{0.01 * vib, 0.01 * vib, 0} + bias.gyro +
           Vec3{spec.gyro_noise * rng.fast_normal(), spec.gyro_noise * rng.fast_normal(), spec.gyro_noise * rng.fast_normal()};
  return r;
}

}  // namespace sensvla::sim
