// Lidar and IMU models and the sensor mounts (see sensors.h); the cameras
// are in camera.h / camera.cpp.
#include "sim/sensors.h"

#include <algorithm>
#include <cmath>
#include <limits>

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

}  // namespace

Pose mount_pose(const Mount& m) { return {rot_z(m.yaw) * rot_y(m.pitch), m.xyz}; }

Pose camera_mount_pose(const Mount& m) { return {rot_z(m.yaw) * rot_y(m.pitch) * optical_to_body(), m.xyz}; }

double lidar_elevation(const LidarSpec& spec, int ring) {
  const double lo = spec.vfov_min_deg * M_PI / 180, hi = spec.vfov_max_deg * M_PI / 180;
  return spec.channels > 1 ? lo + (hi - lo) * ring / (spec.channels - 1) : 0.5 * (lo + hi);
}

double lidar_azimuth(const LidarSpec& spec, int column) { return 2 * M_PI * column / spec.columns; }

namespace {

// The columns' azimuth cosines and sines, kept per thread for the last
// column count seen (sincos on every sweep was ~0.3 % of a sequence's
// instructions).
struct AzimuthTable {
  int columns = -1;
  std::vector<double> cos, sin;
};
const AzimuthTable& azimuth_table(const LidarSpec& spec) {
  thread_local AzimuthTable table;
  if (table.columns != spec.columns) {
    table.cos.resize(spec.columns), table.sin.resize(spec.columns);
    for (int c = 0; c < spec.columns; ++c)
      table.cos[c] = std::cos(lidar_azimuth(spec, c)), table.sin[c] = std::sin(lidar_azimuth(spec, c));
    table.columns = spec.columns;
  }
  return table;
}

}  // namespace

void lidar_sweep(const LidarSpec& spec, const World& world, const std::function<Pose(double)>& pose_at,
                 int segment_hint, Rng& rng, std::vector<LidarPoint>* out, bool fans) {
  out->clear();
  const double period = 1.0 / spec.rate_hz;
  std::vector<double> el(spec.channels), ce(spec.channels), se(spec.channels), inv_ce(spec.channels);
  for (int r = 0; r < spec.channels; ++r) {
    el[r] = lidar_elevation(spec, r), ce[r] = std::cos(el[r]), se[r] = std::sin(el[r]);
    inv_ce[r] = 1 / ce[r];  // the bound below is on each beam's critical path: a multiply, not a division
  }
  const AzimuthTable& azimuths = azimuth_table(spec);
  const Pose start = pose_at(0);
  const RayContext ctx = world.prepare(start.t, spec.max_range, segment_hint);
  // A column's beams are a fan in the plane of the lidar's z axis and the
  // column's azimuth, ring 0 lowest. Over terrain and pile the static hit
  // of a beam, as a distance along the fan's horizontal (t cos elevation),
  // bounds where the next beam up can first hit (World::fan_bounded()), so
  // that beam is cast from there on; a beam that misses bounds the next up
  // to its range or to where it leaves the terrain, whichever is nearer.
  // The same plane holds the objects: the few whose bounding spheres it
  // cuts are found once per column, each with the beam elevations that can
  // meet it (World::fan_objects()); without fans every beam goes through
  // the azimuth bins (cast_objects()), the reference.
  // And a rising beam above every static surface within its range (plus
  // the sweep's motion) meets nothing beyond that height: its static cast
  // stops there, or is not made (with fans; the reference casts it all).
  const double top = world.static_top(start.t.x, start.t.y, spec.max_range + 2.0);
  constexpr double kSlack = 0.05;  // m taken off each bound, against rounding
  std::vector<World::FanObject> column_objects;
  for (int c = 0; c < spec.columns; ++c) {
    const double tc = period * c / spec.columns;
    const Pose pose = pose_at(tc);
    const double ca = azimuths.cos[c], sa = azimuths.sin[c];
    const bool bounded = fans && world.fan_bounded(pose.t, pose.R.column(2));  // up axis: the lidar's z
    const int last = spec.channels - 1;
    auto beam = [&](int r) { return pose.rotate({ce[r] * ca, ce[r] * sa, se[r]}); };
    if (fans) world.fan_objects(ctx, pose.t, pose.rotate({ca, sa, 0}), pose.R.column(2), beam(0), beam(last), &column_objects);
    double reach = 0;  // fan-horizontal distance below which no beam above can hit the static scene
    auto beam_t_max = [&](const Vec3& dw) {
      return fans && dw.z > 0 ? std::min(spec.max_range, (top - pose.t.z) / dw.z) : spec.max_range;
    };
    // In a tunnel (no fan bound there) the lowest and highest beams are cast
    // first, with fans: each beam between is a positive combination of the
    // two, so its walk resumes where both stopped going straight
    // (Tunnel::raycast()). Cast from 0, they are what the loop would cast.
    const bool tunnel = fans && !bounded && ctx.segment >= 0 && last > 0;
    Hit edge_hit[2];
    bool edge_found[2] = {false, false};
    int resume = ctx.segment;
    if (tunnel) {
      int straight[2] = {ctx.segment, ctx.segment};
      for (int k = 0; k < 2; ++k) {
        const Vec3 dw = beam(k ? last : 0);
        const double t_max = beam_t_max(dw);
        edge_found[k] = 0 < t_max && world.cast_static(ctx, pose.t, dw, 0.0, t_max, &edge_hit[k], ctx.segment, &straight[k]);
      }
      resume = Tunnel::shared_run(ctx.segment, straight[0], straight[1]);
    }
    for (int r = 0; r < spec.channels; ++r) {
      const Vec3 ds{ce[r] * ca, ce[r] * sa, se[r]};
      const Vec3 dw = pose.rotate(ds);
      Hit hit;
      const double t_min = bounded ? std::max(0.0, reach - kSlack) * inv_ce[r] : 0.0;
      const double t_max = beam_t_max(dw);
      const bool cast = t_min < t_max;
      bool hit_static;
      if (!tunnel) {
        hit_static = cast && world.cast_static(ctx, pose.t, dw, t_min, t_max, &hit);
      } else if (r == 0 || r == last) {
        hit = edge_hit[r ? 1 : 0], hit_static = edge_found[r ? 1 : 0];
      } else {
        int straight;
        hit_static = cast && world.cast_static(ctx, pose.t, dw, t_min, t_max, &hit, resume, &straight);
      }
      // A beam not cast leaves the bound as it is: the beams below set it
      // for every beam above them.
      if (bounded && cast)
        reach = std::max(reach, (hit_static ? hit.t : world.fan_extent(pose.t, dw, spec.max_range)) * ce[r]);
      const double t_objects = hit_static ? hit.t : spec.max_range;
      const bool found = (fans ? !column_objects.empty() &&
                                     world.cast_fan_objects(column_objects, el[r], pose.t, dw, t_objects, &hit)
                               : world.cast_objects(ctx, pose.t, dw, t_objects, &hit)) ||
                         hit_static;
      if (!found || hit.t < spec.min_range) continue;
      // Returns fade with range and grazing incidence before they vanish.
      const double cos_inc = std::abs(dot(hit.normal, dw));
      const double strength = reflectivity(hit.material) * cos_inc;
      const double frac = hit.t / spec.max_range;
      if (rng.chance(spec.dropout + 0.15 * frac * frac * frac + (strength < 0.03 ? 0.5 : 0.0))) continue;
      const double range = hit.t + spec.range_noise * rng.bounded_normal();
      const double intensity = clamp(255 * strength * (1 + 0.05 * rng.bounded_normal()), 0.0, 255.0);
      out->push_back({static_cast<float>(range * ds.x), static_cast<float>(range * ds.y),
                      static_cast<float>(range * ds.z), static_cast<float>(intensity), static_cast<float>(tc),
                      static_cast<uint16_t>(r)});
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
