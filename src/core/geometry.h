// What the simulator and the dataset pipeline share of rigid transforms:
// the rotation of a pose as the recordings carry it, a unit quaternion in
// ROS order (x, y, z, w; p_parent = R p_child + t, REP-103 axes), and its
// row-major 3x3 matrix. The simulator (sim/geometry.h: matrices, for its
// ray casters) writes its poses' quaternions with quat_from_matrix and
// reads TF messages back with matrix_from_quat; the dataset
// (data/geometry.h: quaternions, for slerp) rotates with matrix_from_quat.
// Header-only and torch-free.
#pragma once

#include <array>
#include <cmath>

namespace sensvla::geometry {

using Matrix3 = std::array<double, 9>;  // row-major
struct Quaternion {
  double x = 0, y = 0, z = 0, w = 1;
};

// The rotation matrix of a unit quaternion.
inline Matrix3 matrix_from_quat(const Quaternion& q) {
  const double x = q.x, y = q.y, z = q.z, w = q.w;
  return {1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
          2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
          2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
}

// The unit quaternion of a rotation matrix by Shepperd's method (stable for
// every rotation), with w >= 0: one canonical sign, so files are reproducible.
inline Quaternion quat_from_matrix(const Matrix3& r) {
  auto m = [&r](int i, int j) { return r[static_cast<size_t>(3 * i + j)]; };
  const double tr = m(0, 0) + m(1, 1) + m(2, 2);
  Quaternion q;
  if (tr > 0) {
    const double s = std::sqrt(tr + 1.0) * 2;
    q = {(m(2, 1) - m(1, 2)) / s, (m(0, 2) - m(2, 0)) / s, (m(1, 0) - m(0, 1)) / s, 0.25 * s};
  } else if (m(0, 0) > m(1, 1) && m(0, 0) > m(2, 2)) {
    const double s = std::sqrt(1.0 + m(0, 0) - m(1, 1) - m(2, 2)) * 2;
    q = {0.25 * s, (m(0, 1) + m(1, 0)) / s, (m(0, 2) + m(2, 0)) / s, (m(2, 1) - m(1, 2)) / s};
  } else if (m(1, 1) > m(2, 2)) {
    const double s = std::sqrt(1.0 + m(1, 1) - m(0, 0) - m(2, 2)) * 2;
    q = {(m(0, 1) + m(1, 0)) / s, 0.25 * s, (m(1, 2) + m(2, 1)) / s, (m(0, 2) - m(2, 0)) / s};
  } else {
    const double s = std::sqrt(1.0 + m(2, 2) - m(0, 0) - m(1, 1)) * 2;
    q = {(m(0, 2) + m(2, 0)) / s, (m(1, 2) + m(2, 1)) / s, 0.25 * s, (m(1, 0) - m(0, 1)) / s};
  }
  if (q.w < 0) q = {-q.x, -q.y, -q.z, -q.w};
  return q;
}

}  // namespace sensvla::geometry
