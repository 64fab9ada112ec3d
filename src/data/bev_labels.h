// Ground-truth BEV labels of a sample: the simulator's /ground_truth/bev map
// (docs/sim.md) decoded and resampled onto the grid of the BEV map B in the
// lidar_front frame at the sample's t0. BEV pretraining (lidar/bev_pretrain.h)
// turns the result into tensors. Torch-free.
//
// Source map (one per front sweep, frame lidar_front at the sweep stamp,
// sensor_msgs/Image, little endian): row iy runs along +y, column ix along
// +x, cell (iy, ix) centred at (x_min + (ix + 1/2) res, y_min + (iy + 1/2)
// res) of the lidar_front x-y plane. Encoding 16SC2 (the simulator's):
// channel 0 = bare-ground z in lidar_front in mm, 1 = simulator class id
// (0 none, 1 ground, 2 pile, 3 wall, 4 dump target, 5 rock) + 8 x occupancy
// (something > 0.3 m above the bare ground). Encoding 32FC3 (earlier
// recordings): float channels 0 = bare-ground z (m), 1 = occupancy 0/1,
// 2 = class id. The message carries no extent or resolution, so the grid
// is a parameter (GroundTruthGrid, defaults = the simulator's BevSpec).
//
// Resampling, per label cell of B's grid (cell = stride x stride pillars):
// n x n sub-samples, n = max(1, round(cell / res)), at the points
// (x, y, 0) of lidar_front at t0 spread evenly over the cell. Each one is
// moved into the world (odom) with the pose of lidar_front at t0, and looked
// up in the map by inverting the simulator's own sampling: the map cell
// whose lidar_front-plane point at the map stamp lies over the same world
// (x, y) (a 2x2 solve, exact for any pitch and roll), nearest cell. When
// the map is from t0 itself and the grids align (the default grids do: the
// label grid's origin and cell are whole multiples of the map's), every
// sub-sample is a map cell centre and the mapping is the identity.
// Aggregation over the sub-samples:
//   occupancy  1 when any sub-sample is occupied;
//   cls        the most frequent object class (1..4) among the occupied
//              sub-samples (ties: the lower class), 0 when unoccupied;
//   ground     mean bare-ground z, re-expressed in lidar_front at t0;
//   valid      1 when every sub-sample falls inside the map.
//
// Legend: H x W the label grid (rows along y, columns along x).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "data/geometry.h"

namespace sensvla::io::msg {
struct Image;
}

namespace sensvla::data {

inline constexpr const char* kGroundTruthBevTopic = "/ground_truth/bev";

// Label classes: 0 background (nothing rises > 0.3 m: bare ground, thin
// pile edges), 1 pile, 2 wall, 3 dump target, 4 rock.
constexpr int kBevLabelClasses = 4;
// "background", "pile", "wall", "dump_target", "rock"
const char* bev_label_class_name(int label_class);
// Simulator class id -> label class (none and ground -> 0); BadInput outside 0..5.
int bev_label_class(int sim_class);

// The simulator map's geometry (src/sim/presets.h BevSpec; a test holds the two equal).
struct GroundTruthGrid {
  double x_min = -30.4, y_min = -25.6, resolution = 0.4;
  int width = 176, height = 128;  // cells along x, along y
};

// One decoded map, row-major (height, width).
struct GroundTruthBev {
  int64_t stamp_ns = 0;
  int width = 0, height = 0;
  std::vector<float> ground;        // bare-ground z in lidar_front at stamp_ns, m
  std::vector<uint8_t> occupied;    // 0/1
  std::vector<uint8_t> sim_class;   // simulator class id 0..5
};

// Checks the frame id (the recording's front lidar frame), encoding 16SC2 or 32FC3,
// little endian, the grid's size, step, finite values, occupancy 0/1 and
// class ids; errors name `where` and the field.
void decode_ground_truth_bev(const io::msg::Image& image, const GroundTruthGrid& grid, const std::string& frame,
                             const std::string& where, GroundTruthBev* out);

// B's grid in lidar_front: column c covers x in x_min + [c, c + 1) cell,
// row r covers y in y_min + [r, r + 1) cell.
struct LabelGrid {
  double x_min = 0, y_min = 0, cell = 0;
  int width = 0, height = 0;  // W, H
};

// Labels of one sample, row-major (H, W).
struct BevLabelMap {
  int width = 0, height = 0;
  std::vector<uint8_t> occupancy;  // 0/1
  std::vector<uint8_t> cls;        // 0..kBevLabelClasses
  std::vector<float> ground;       // bare-ground z in lidar_front at t0, m
  std::vector<uint8_t> valid;      // 0/1
};

// `odom_from_map` / `odom_from_t0`: pose of lidar_front in odom at the map's
// stamp and at t0 (odometry pose x lidar_front extrinsics).
void resample_ground_truth_bev(const GroundTruthBev& map, const GroundTruthGrid& source, const Pose& odom_from_map,
                               const Pose& odom_from_t0, const LabelGrid& grid, BevLabelMap* out);

}  // namespace sensvla::data
