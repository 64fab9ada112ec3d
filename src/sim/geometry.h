// Small fixed-size 3-D geometry for the simulator: vectors, rotation
// matrices and rigid poses (REP-103: x forward, y left, z up, metres,
// radians). Header-only and allocation-free because the ray casters call
// these in their inner loops. The quaternion conversions are the ones the
// dataset pipeline reads recordings with (core/geometry.h).
#pragma once

#include <cmath>

#include "core/geometry.h"

namespace sensvla::sim {

struct Vec3 {
  double x = 0, y = 0, z = 0;
};
inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline Vec3 operator*(Vec3 a, double s) { return {s * a.x, s * a.y, s * a.z}; }
inline double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 cross(Vec3 a, Vec3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
inline double norm(Vec3 a) { return std::sqrt(dot(a, a)); }
// Componentwise 1 / a; a zero component gives an infinity of its sign (IEEE).
inline Vec3 reciprocal(Vec3 a) { return {1.0 / a.x, 1.0 / a.y, 1.0 / a.z}; }
inline Vec3 normalized(Vec3 a) {
  const double n = norm(a);
  return n > 0 ? (1.0 / n) * a : a;
}

// Row-major 3x3 rotation; columns are the rotated frame's axes in the parent.
struct Mat3 {
  double m[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  Vec3 operator*(Vec3 v) const {
    return {m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z, m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
            m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z};
  }
  Mat3 operator*(const Mat3& b) const {
    Mat3 r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r.m[i][j] = m[i][0] * b.m[0][j] + m[i][1] * b.m[1][j] + m[i][2] * b.m[2][j];
    return r;
  }
  Mat3 transposed() const {
    Mat3 r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) r.m[i][j] = m[j][i];
    return r;
  }
  Vec3 column(int j) const { return {m[0][j], m[1][j], m[2][j]}; }
};

inline Mat3 rot_z(double a) {
  Mat3 r;
  const double c = std::cos(a), s = std::sin(a);
  r.m[0][0] = c, r.m[0][1] = -s, r.m[1][0] = s, r.m[1][1] = c;
  return r;
}
inline Mat3 rot_y(double a) {
  Mat3 r;
  const double c = std::cos(a), s = std::sin(a);
  r.m[0][0] = c, r.m[0][2] = s, r.m[2][0] = -s, r.m[2][2] = c;
  return r;
}
inline Mat3 rot_x(double a) {
  Mat3 r;
  const double c = std::cos(a), s = std::sin(a);
  r.m[1][1] = c, r.m[1][2] = -s, r.m[2][1] = s, r.m[2][2] = c;
  return r;
}
// Intrinsic yaw-pitch-roll (z, then y, then x), the usual vehicle convention.
inline Mat3 rot_ypr(double yaw, double pitch, double roll) { return rot_z(yaw) * rot_y(pitch) * rot_x(roll); }

// A pose's rotation as a recording carries it (core/geometry.h, shared with
// the dataset pipeline).
using Quat = geometry::Quaternion;
inline Quat to_quat(const Mat3& r) {
  const auto& m = r.m;
  return geometry::quat_from_matrix({m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2]});
}
inline Mat3 from_quat(const Quat& q) {
  const geometry::Matrix3 e = geometry::matrix_from_quat(q);
  Mat3 r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.m[i][j] = e[static_cast<size_t>(3 * i + j)];
  return r;
}

// Rigid transform: p_parent = R * p_child + t.
struct Pose {
  Mat3 R;
  Vec3 t;
  Vec3 apply(Vec3 p) const { return R * p + t; }
  Vec3 rotate(Vec3 v) const { return R * v; }
  Pose operator*(const Pose& b) const { return {R * b.R, R * b.t + t}; }
  Pose inverse() const {
    const Mat3 rt = R.transposed();
    return {rt, -1.0 * (rt * t)};
  }
};

// Linear interpolation of translation and (re-orthonormalised) rotation; the
// poses interpolated here are 1 ms apart, where this is exact to 1e-9.
inline Pose lerp(const Pose& a, const Pose& b, double s) {
  Pose p;
  p.t = a.t + s * (b.t - a.t);
  Vec3 x = normalized(a.R.column(0) + s * (b.R.column(0) - a.R.column(0)));
  Vec3 z = a.R.column(2) + s * (b.R.column(2) - a.R.column(2));
  Vec3 y = normalized(cross(z, x));
  z = cross(x, y);
  for (int i = 0; i < 3; ++i) {
    const double cx[3] = {x.x, x.y, x.z}, cy[3] = {y.x, y.y, y.z}, cz[3] = {z.x, z.y, z.z};
    p.R.m[i][0] = cx[i], p.R.m[i][1] = cy[i], p.R.m[i][2] = cz[i];
  }
  return p;
}

inline double wrap_angle(double a) {
  while (a > M_PI) a -= 2 * M_PI;
  while (a < -M_PI) a += 2 * M_PI;
  return a;
}
inline double clamp(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

}  // namespace sensvla::sim
