// Decoding and resampling of the simulator's BEV ground truth (see bev_labels.h).
#include "data/bev_labels.h"

#include <array>
#include <cmath>
#include <cstring>

#include "core/error.h"
#include "io/ros_messages.h"

namespace sensvla::data {

const char* bev_label_class_name(int c) {
  static const char* const names[] = {"background", "pile", "wall", "dump_target", "rock"};
  if (c < 0 || c > kBevLabelClasses) throw_bad_input("BEV label class " + std::to_string(c) + " outside 0..4");
  return names[c];
}

int bev_label_class(int sim_class) {
  switch (sim_class) {
    case 0:  // none
    case 1:  // ground
      return 0;
    case 2: return 1;  // pile
    case 3: return 2;  // wall
    case 4: return 3;  // dump target
    case 5: return 4;  // rock
    default:
      throw_bad_input("BEV simulator class id " + std::to_string(sim_class) + " outside 0..5");
  }
}

void decode_ground_truth_bev(const io::msg::Image& image, const GroundTruthGrid& grid, const std::string& frame,
                             const std::string& where, GroundTruthBev* out) {
  auto fail = [&](const std::string& what) { throw_bad_input(where + ": " + what); };
  if (image.header.frame_id != frame) fail("header.frame_id: expected '" + frame + "', found '" + image.header.frame_id + "'");
  const bool packed = image.encoding == "16SC2";
  if (!packed && image.encoding != "32FC3") fail("encoding: expected '16SC2' or '32FC3', found '" + image.encoding + "'");
  if (image.is_bigendian) fail("is_bigendian: expected 0 (little endian)");
  if (static_cast<int64_t>(image.width) != grid.width || static_cast<int64_t>(image.height) != grid.height) {
    fail("size: expected " + std::to_string(grid.width) + " x " + std::to_string(grid.height) + " cells, found " +
         std::to_string(image.width) + " x " + std::to_string(image.height));
  }
  const size_t cell_bytes = packed ? 4 : 12;
  const size_t row = size_t{image.width} * cell_bytes;
  if (image.step < row) fail("step: expected >= " + std::to_string(row) + ", found " + std::to_string(image.step));
  if (image.data.size() < size_t{image.step} * image.height) {
    fail("data: expected " + std::to_string(size_t{image.step} * image.height) + " bytes, found " +
         std::to_string(image.data.size()));
  }
  out->stamp_ns = static_cast<int64_t>(io::time_to_ns(image.header.stamp));
  out->width = grid.width;
  out->height = grid.height;
  const size_t cells = size_t(grid.width) * size_t(grid.height);
  out->ground.resize(cells);
  out->occupied.resize(cells);
  out->sim_class.resize(cells);
  for (int iy = 0; iy < grid.height; ++iy) {
    const uint8_t* src = image.data.data() + size_t(iy) * image.step;
    for (int ix = 0; ix < grid.width; ++ix) {
      const uint8_t* p = src + size_t(ix) * cell_bytes;
      const size_t k = size_t(iy) * grid.width + ix;
      auto cell = [&] { return "cell (" + std::to_string(iy) + ", " + std::to_string(ix) + ")"; };
      if (packed) {
        // Channel 0: ground z in mm; channel 1: class id + 8 x occupancy.
        auto int16_at = [&](int at) { return static_cast<int16_t>(static_cast<uint16_t>(p[at] | p[at + 1] << 8)); };
        const int z = int16_at(0), label = int16_at(2);
        if (label < 0 || label > 13 || (label & 7) > 5) {
          fail(cell() + ": label: expected a class id in 0..5 plus 8 when occupied, found " + std::to_string(label));
        }
        out->ground[k] = static_cast<float>(z * 1e-3);
        out->occupied[k] = static_cast<uint8_t>(label >> 3);
        out->sim_class[k] = static_cast<uint8_t>(label & 7);
        continue;
      }
      std::array<float, 3> v;
      std::memcpy(v.data(), p, 12);
      if (!std::isfinite(v[0])) fail(cell() + ": non-finite ground height");
      if (v[1] != 0.f && v[1] != 1.f) fail(cell() + ": occupancy: expected 0 or 1, found " + std::to_string(v[1]));
      if (!(v[2] >= 0.f && v[2] <= 5.f) || v[2] != std::floor(v[2])) {
        fail(cell() + ": class: expected an id in 0..5, found " + std::to_string(v[2]));
      }
      out->ground[k] = v[0];
      out->occupied[k] = static_cast<uint8_t>(v[1]);
      out->sim_class[k] = static_cast<uint8_t>(v[2]);
    }
  }
}

void resample_ground_truth_bev(const GroundTruthBev& map, const GroundTruthGrid& source, const Pose& odom_from_map,
                               const Pose& odom_from_t0, const LabelGrid& grid, BevLabelMap* out) {
  if (map.width != source.width || map.height != source.height) {
    throw_internal("resample_ground_truth_bev: map size differs from its grid");
  }
  const int n = std::max(1, static_cast<int>(std::lround(grid.cell / source.resolution)));
  // World x-y of the map-plane point (u, v, 0) is A (u, v) + t_xy; inverting
  // A is how the simulator's sampling is undone.
  const auto m = rotation_matrix(odom_from_map.rotation);
  const Vec3& tm = odom_from_map.translation;
  const double det = m[0] * m[4] - m[1] * m[3];
  if (!(std::abs(det) > 0.25) || !(std::abs(m[8]) > 0.25)) {
    throw_bad_input("BEV ground truth: lidar_front at the map stamp is tilted by more than 75 degrees");
  }
  const auto r0 = rotation_matrix(odom_from_t0.rotation);
  const Vec3& t0 = odom_from_t0.translation;

  const size_t cells = size_t(grid.width) * size_t(grid.height);
  out->width = grid.width;
  out->height = grid.height;
  out->occupancy.assign(cells, 0);
  out->cls.assign(cells, 0);
  out->ground.assign(cells, 0.f);
  out->valid.assign(cells, 0);
  for (int r = 0; r < grid.height; ++r) {
    for (int c = 0; c < grid.width; ++c) {
      std::array<int, kBevLabelClasses + 1> votes{};
      int inside = 0;
      bool occupied = false;
      double ground = 0;
      for (int a = 0; a < n; ++a) {
        for (int b = 0; b < n; ++b) {
          const double x = grid.x_min + (c + (b + 0.5) / n) * grid.cell;
          const double y = grid.y_min + (r + (a + 0.5) / n) * grid.cell;
          const Vec3 w = odom_from_t0.apply({x, y, 0});
          const double dx = w[0] - tm[0], dy = w[1] - tm[1];
          const double u = (m[4] * dx - m[1] * dy) / det, v = (-m[3] * dx + m[0] * dy) / det;
          const int64_t ix = static_cast<int64_t>(std::floor((u - source.x_min) / source.resolution));
          const int64_t iy = static_cast<int64_t>(std::floor((v - source.y_min) / source.resolution));
          if (ix < 0 || iy < 0 || ix >= source.width || iy >= source.height) continue;
          const size_t k = size_t(iy) * source.width + size_t(ix);
          ++inside;
          // The world point under w whose z in the map frame is the map's
          // ground value, then its z in lidar_front at t0.
          const double gz = tm[2] + (map.ground[k] - m[2] * dx - m[5] * dy) / m[8];
          ground += r0[2] * (w[0] - t0[0]) + r0[5] * (w[1] - t0[1]) + r0[8] * (gz - t0[2]);
          if (map.occupied[k]) {
            occupied = true;
            ++votes[bev_label_class(map.sim_class[k])];
          }
        }
      }
      const size_t cell = size_t(r) * grid.width + c;
      if (inside == 0) continue;
      out->valid[cell] = inside == n * n;
      out->ground[cell] = static_cast<float>(ground / inside);
      if (!occupied) continue;
      out->occupancy[cell] = 1;
      int best = 0;
      for (int k = 1; k <= kBevLabelClasses; ++k)
        if (votes[k] > votes[best] || (best == 0 && votes[k] > 0)) best = k;
      out->cls[cell] = static_cast<uint8_t>(best);
    }
  }
}

}  // namespace sensvla::data
