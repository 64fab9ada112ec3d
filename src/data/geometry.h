// Rigid transforms for time sync and ego-motion compensation: a pose is a
// unit quaternion plus a translation (the transform that maps points of the
// child frame into the parent frame, as in ROS: p_parent = R p_child + t).
// Interpolation between two poses is "decoupled SE(3)": translation linear
// in time, rotation by slerp. For the 25 Hz odometry of a loader that turns
// at most ~0.5 rad/s this differs from the SE(3) geodesic by well under a
// millimetre over one 40 ms interval, and it reduces exactly to SE(2) linear
// + yaw interpolation for planar motion. The quaternion-to-matrix step is
// the simulator's (core/geometry.h). Torch-free, header-only.
#pragma once

#include <array>
#include <cmath>

#include "core/geometry.h"

namespace sensvla::data {

struct Quat {
  double w = 1, x = 0, y = 0, z = 0;
};

inline Quat operator*(const Quat& a, const Quat& b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
inline Quat conjugate(const Quat& q) { return {q.w, -q.x, -q.y, -q.z}; }
inline Quat normalized(const Quat& q) {
  const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}
inline Quat quat_from_yaw(double yaw) { return {std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)}; }
// Heading about z of a rotation (ZYX Euler yaw).
inline double yaw_of(const Quat& q) {
  return std::atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z));
}

using Vec3 = std::array<double, 3>;

// 3x3 row-major rotation matrix of a unit quaternion.
inline std::array<double, 9> rotation_matrix(const Quat& q) { return geometry::matrix_from_quat({q.x, q.y, q.z, q.w}); }

inline Vec3 rotate(const Quat& q, const Vec3& v) {
  const auto m = rotation_matrix(q);
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
          m[6] * v[0] + m[7] * v[1] + m[8] * v[2]};
}

struct Pose {
  Quat rotation;
  Vec3 translation{0, 0, 0};

  Vec3 apply(const Vec3& p) const {
    const Vec3 r = rotate(rotation, p);
    return {r[0] + translation[0], r[1] + translation[1], r[2] + translation[2]};
  }
};

// (a * b) maps b's child frame into a's parent frame.
inline Pose compose(const Pose& a, const Pose& b) { return {normalized(a.rotation * b.rotation), a.apply(b.translation)}; }
inline Pose inverse(const Pose& p) {
  const Quat inv = conjugate(p.rotation);
  const Vec3 t = rotate(inv, p.translation);
  return {inv, {-t[0], -t[1], -t[2]}};
}

// Spherical interpolation along the shorter arc; u in [0, 1].
inline Quat slerp(const Quat& a, Quat b, double u) {
  double dot = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
  if (dot < 0) {  // q and -q are the same rotation: take the short way round
    b = {-b.w, -b.x, -b.y, -b.z};
    dot = -dot;
  }
  if (dot > 0.9999995) {  // nearly equal: slerp's sin(theta) would lose all digits
    return normalized({a.w + u * (b.w - a.w), a.x + u * (b.x - a.x), a.y + u * (b.y - a.y), a.z + u * (b.z - a.z)});
  }
  const double theta = std::acos(dot);
  const double s = std::sin(theta);
  const double ka = std::sin((1 - u) * theta) / s, kb = std::sin(u * theta) / s;
  return {ka * a.w + kb * b.w, ka * a.x + kb * b.x, ka * a.y + kb * b.y, ka * a.z + kb * b.z};
}

inline Pose interpolate(const Pose& a, const Pose& b, double u) {
  return {slerp(a.rotation, b.rotation, u),
          {a.translation[0] + u * (b.translation[0] - a.translation[0]),
           a.translation[1] + u * (b.translation[1] - a.translation[1]),
           a.translation[2] + u * (b.translation[2] - a.translation[2])}};
}

}  // namespace sensvla::data
