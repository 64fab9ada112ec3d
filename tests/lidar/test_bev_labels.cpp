// BEV ground-truth labels (data/bev_labels.h, data/bev_samples.h): the
// simulator's map moved onto B's grid in lidar_front at t0. Hand-made maps
// check the aggregation, a known object under a moved and turned machine
// lands in the right cell, a pitched map gives the right ground height;
// on a simulated recording the obstacle returns of the lidar fall into
// occupied label cells and the pretraining cloud is the policy's cloud.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "core/config.h"
#include "data/assembler.h"
#include "data/bev_labels.h"
#include "data/bev_samples.h"
#include "data/dataset.h"
#include "io/ros_messages.h"
#include "sim/presets.h"
#include "sim/simulator.h"
#include "test_util.h"

namespace sensvla::data {
namespace {

using sensvla::testing::error_of;

// tiny's grid: 128 x 64 pillars of 0.4 m, stride 2 -> 64 x 32 cells of 0.8 m.
LabelGrid tiny_grid() { return {-19.2, -12.8, 0.8, 64, 32}; }

GroundTruthBev empty_map(const GroundTruthGrid& g, float ground = -3.6f) {
  GroundTruthBev m;
  m.width = g.width, m.height = g.height;
  m.ground.assign(size_t(g.width) * g.height, ground);
  m.occupied.assign(m.ground.size(), 0);
  m.sim_class.assign(m.ground.size(), 1);  // ground
  return m;
}

void put(GroundTruthBev& m, int iy, int ix, int sim_class) {
  const size_t k = size_t(iy) * m.width + ix;
  m.occupied[k] = 1;
  m.sim_class[k] = static_cast<uint8_t>(sim_class);
}

Pose pose(double x, double y, double z, double yaw, double pitch = 0) {
  const Quat q_pitch{std::cos(pitch / 2), 0, std::sin(pitch / 2), 0};
  return {normalized(quat_from_yaw(yaw) * q_pitch), {x, y, z}};
}

TEST(GroundTruthBev, GridIsTheSimulatorsAndClassesMap) {
  const sim::BevSpec spec;
  const GroundTruthGrid grid;
  EXPECT_DOUBLE_EQ(grid.x_min, spec.x_min);
  EXPECT_DOUBLE_EQ(grid.y_min, spec.y_min);
  EXPECT_DOUBLE_EQ(grid.resolution, spec.resolution);
  EXPECT_EQ(grid.width, std::lround((spec.x_max - spec.x_min) / spec.resolution));
  EXPECT_EQ(grid.height, std::lround((spec.y_max - spec.y_min) / spec.resolution));
  EXPECT_EQ(bev_label_class(0), 0);
  EXPECT_EQ(bev_label_class(1), 0);
  EXPECT_STREQ(bev_label_class_name(bev_label_class(2)), "pile");
  EXPECT_STREQ(bev_label_class_name(bev_label_class(3)), "wall");
  EXPECT_STREQ(bev_label_class_name(bev_label_class(4)), "dump_target");
  EXPECT_STREQ(bev_label_class_name(bev_label_class(5)), "rock");
  EXPECT_NE(error_of([] { bev_label_class(6); }).find("outside 0..5"), std::string::npos);
}

// Map and t0 in the same place: each 0.8 m label cell is 2 x 2 map cells.
TEST(GroundTruthBev, AlignedGridsAggregateTwoByTwo) {
  const GroundTruthGrid src;
  GroundTruthBev map = empty_map(src);
  for (int iy = 0; iy < src.height; ++iy)
    for (int ix = 0; ix < src.width; ++ix) map.ground[size_t(iy) * src.width + ix] = -3.6f + 0.01f * ix;
  // Label cell (r, c) = map cells iy = 32 + 2r + {0, 1}, ix = 28 + 2c + {0, 1}.
  const int r = 10, c = 40, iy = 32 + 2 * r, ix = 28 + 2 * c;
  put(map, iy + 1, ix, 2);                                            // (r, c): one pile cell
  put(map, iy, ix + 2, 3), put(map, iy + 1, ix + 3, 3), put(map, iy, ix + 3, 2);  // (r, c+1): wall 2 : pile 1
  put(map, iy + 2, ix, 3), put(map, iy + 3, ix + 1, 2);              // (r+1, c): tie -> pile
  const Pose here = pose(105.0, -42.0, 3.6, 0.7);
  BevLabelMap labels;
  resample_ground_truth_bev(map, src, here, here, tiny_grid(), &labels);
  ASSERT_EQ(labels.width, 64);
  ASSERT_EQ(labels.height, 32);
  for (int rr = 0; rr < 32; ++rr) {
    for (int cc = 0; cc < 64; ++cc) {
      const size_t k = size_t(rr) * 64 + cc;
      const int want = rr == r && cc == c ? 1 : rr == r && cc == c + 1 ? 2 : rr == r + 1 && cc == c ? 1 : 0;
      EXPECT_EQ(labels.cls[k], want) << rr << ", " << cc;
      EXPECT_EQ(labels.occupancy[k], want ? 1 : 0) << rr << ", " << cc;
      EXPECT_EQ(labels.valid[k], 1);
      EXPECT_NEAR(labels.ground[k], -3.6 + 0.01 * (28 + 2 * cc + 0.5), 1e-5);
    }
  }
}

// The sensvla-2b grid is the map's grid: resampling at t0 is the identity.
TEST(GroundTruthBev, SameGridIsIdentity) {
  const GroundTruthGrid src;
  GroundTruthBev map = empty_map(src);
  for (int i = 0; i < 300; ++i) put(map, (i * 37) % src.height, (i * 53) % src.width, 2 + i % 4);
  LidarConfig lidar;  // sensvla-2b: 352 x 256 pillars of 0.2 m, stride 2
  const LabelGrid grid{lidar.x_min, lidar.y_min, 0.4, 176, 128};
  const Pose here = pose(-3.0, 8.0, 3.6, -2.0);
  BevLabelMap labels;
  resample_ground_truth_bev(map, src, here, here, grid, &labels);
  for (size_t k = 0; k < map.occupied.size(); ++k) {
    ASSERT_EQ(labels.occupancy[k], map.occupied[k]) << k;
    ASSERT_EQ(labels.cls[k], map.occupied[k] ? bev_label_class(map.sim_class[k]) : 0) << k;
    ASSERT_EQ(labels.valid[k], 1) << k;
  }
}

// A dump target seen in the map of a sweep 0.1 s earlier, from 2 m further
// back and 0.05 rad less turned, lands in the label cell of its position in
// lidar_front at t0 (and nowhere more than one cell away).
TEST(GroundTruthBev, KnownObjectLandsInItsCellAfterEgoMotion) {
  const GroundTruthGrid src;
  const Pose at_map = pose(10.0, 5.0, 3.6, 0.30), at_t0 = pose(11.9, 5.6, 3.6, 0.35);
  const Vec3 object = at_t0.apply({6.2, -3.1, 0});  // world; lidar_front at t0: (6.2, -3.1)
  const Vec3 in_map = inverse(at_map).apply(object);
  GroundTruthBev map = empty_map(src);
  for (int iy = 0; iy < src.height; ++iy) {
    for (int ix = 0; ix < src.width; ++ix) {
      const double u = src.x_min + (ix + 0.5) * src.resolution, v = src.y_min + (iy + 0.5) * src.resolution;
      if (std::hypot(u - in_map[0], v - in_map[1]) < 0.6) put(map, iy, ix, 4);
    }
  }
  BevLabelMap labels;
  resample_ground_truth_bev(map, src, at_map, at_t0, tiny_grid(), &labels);
  // (6.2, -3.1): column floor((6.2 + 19.2) / 0.8) = 31, row floor((-3.1 + 12.8) / 0.8) = 12.
  EXPECT_EQ(labels.occupancy[12 * 64 + 31], 1);
  EXPECT_EQ(labels.cls[12 * 64 + 31], 3);  // dump_target
  int occupied = 0;
  for (int r = 0; r < 32; ++r) {
    for (int c = 0; c < 64; ++c) {
      if (!labels.occupancy[size_t(r) * 64 + c]) continue;
      ++occupied;
      EXPECT_LE(std::abs(r - 12), 1) << r << ", " << c;
      EXPECT_LE(std::abs(c - 31), 1) << r << ", " << c;
    }
  }
  EXPECT_GE(occupied, 1);
}

// Flat world ground at z = 0. The map comes from a lidar 3.6 m up pitched
// by 0.05 rad, t0 from the same lidar level and 1 m further: the ground at
// t0 must read -3.6 everywhere, which only holds if the map's lidar-frame z
// is taken back through the world.
TEST(GroundTruthBev, GroundHeightThroughAPitchedMap) {
  const GroundTruthGrid src;
  const Pose at_map = pose(0, 0, 3.6, 0.0, 0.05), at_t0 = pose(1.0, 0, 3.6, 0.0);
  const Pose map_from_world = inverse(at_map);
  GroundTruthBev map = empty_map(src);
  for (int iy = 0; iy < src.height; ++iy) {
    for (int ix = 0; ix < src.width; ++ix) {
      const Vec3 p = at_map.apply({src.x_min + (ix + 0.5) * src.resolution, src.y_min + (iy + 0.5) * src.resolution, 0});
      map.ground[size_t(iy) * src.width + ix] = static_cast<float>(map_from_world.apply({p[0], p[1], 0})[2]);
    }
  }
  // The naive reading (the map's value as the label) is off by metres at range.
  EXPECT_GT(std::abs(map.ground[0] + 3.6), 1.0);
  BevLabelMap labels;
  resample_ground_truth_bev(map, src, at_map, at_t0, tiny_grid(), &labels);
  for (size_t k = 0; k < labels.ground.size(); ++k) {
    ASSERT_EQ(labels.valid[k], 1);
    ASSERT_NEAR(labels.ground[k], -3.6, 0.03) << k;
  }
}

TEST(GroundTruthBev, CellsOffTheMapAreInvalid) {
  const GroundTruthGrid src;
  LidarConfig lidar;
  const LabelGrid grid{lidar.x_min, lidar.y_min, 0.4, 176, 128};
  const Pose at_map = pose(0, 0, 3.6, 0), at_t0 = pose(2.0, 0, 3.6, 0);  // 2 m further: the front 5 columns are off the map
  BevLabelMap labels;
  resample_ground_truth_bev(empty_map(src), src, at_map, at_t0, grid, &labels);
  for (int r = 0; r < 128; ++r) {
    for (int c = 0; c < 176; ++c) ASSERT_EQ(labels.valid[size_t(r) * 176 + c], c < 171 ? 1 : 0) << r << ", " << c;
  }
}

TEST(GroundTruthBev, DecodeChecksTheLayout) {
  GroundTruthGrid grid;
  grid.width = 3, grid.height = 2;
  io::msg::Image image;
  image.header.frame_id = "lidar_front";
  image.header.stamp = io::time_from_ns(1'500'000'000);
  image.width = 3, image.height = 2, image.encoding = "32FC3", image.step = 36;
  std::vector<float> cells = {-3.5f, 0, 1, -3.5f, 1, 2, -3.4f, 1, 3, -3.5f, 0, 0, -3.6f, 1, 5, -3.7f, 1, 4};
  image.data.resize(cells.size() * 4);
  std::memcpy(image.data.data(), cells.data(), image.data.size());
  GroundTruthBev map;
  decode_ground_truth_bev(image, grid, "lidar_front", "f.mcap", &map);
  EXPECT_EQ(map.stamp_ns, 1'500'000'000);
  EXPECT_EQ(map.occupied, (std::vector<uint8_t>{0, 1, 1, 0, 1, 1}));
  EXPECT_EQ(map.sim_class, (std::vector<uint8_t>{1, 2, 3, 0, 5, 4}));
  EXPECT_FLOAT_EQ(map.ground[2], -3.4f);

  auto bad = [&](auto change) {
    io::msg::Image copy = image;
    change(copy);
    return error_of([&] { decode_ground_truth_bev(copy, grid, "lidar_front", "f.mcap: offset 9", &map); });
  };
  EXPECT_NE(bad([](auto& i) { i.encoding = "32FC1"; }).find("f.mcap: offset 9: encoding: expected '16SC2' or '32FC3'"),
            std::string::npos);
  EXPECT_NE(bad([](auto& i) { i.width = 4; }).find("size: expected 3 x 2 cells, found 4 x 2"), std::string::npos);
  EXPECT_NE(bad([](auto& i) { i.header.frame_id = "base_link"; }).find("frame_id"), std::string::npos);
  EXPECT_NE(bad([](auto& i) { i.data.resize(20); }).find("data: expected 72 bytes"), std::string::npos);
  EXPECT_NE(bad([](auto& i) { float v = 7; std::memcpy(i.data.data() + 8, &v, 4); }).find("cell (0, 0): class"),
            std::string::npos);
  EXPECT_NE(bad([](auto& i) { float v = 0.5f; std::memcpy(i.data.data() + 16, &v, 4); }).find("cell (0, 1): occupancy"),
            std::string::npos);
}

// The simulator's layout: int16 ground z in mm, int16 class id + 8 x
// occupancy, little endian; the same cells as the float layout above.
TEST(GroundTruthBev, DecodeReadsThePackedLayout) {
  GroundTruthGrid grid;
  grid.width = 3, grid.height = 2;
  io::msg::Image image;
  image.header.frame_id = "lidar_front";
  image.width = 3, image.height = 2, image.encoding = "16SC2", image.step = 12;
  const std::vector<int16_t> cells = {-3500, 1, -3500, 10, -3400, 11, -3500, 0, 32767, 13, -32767, 12};
  for (int16_t v : cells) {
    image.data.push_back(static_cast<uint8_t>(static_cast<uint16_t>(v) & 0xff));
    image.data.push_back(static_cast<uint8_t>(static_cast<uint16_t>(v) >> 8));
  }
  GroundTruthBev map;
  decode_ground_truth_bev(image, grid, "lidar_front", "f.mcap", &map);
  EXPECT_EQ(map.occupied, (std::vector<uint8_t>{0, 1, 1, 0, 1, 1}));
  EXPECT_EQ(map.sim_class, (std::vector<uint8_t>{1, 2, 3, 0, 5, 4}));
  EXPECT_FLOAT_EQ(map.ground[0], -3.5f);
  EXPECT_FLOAT_EQ(map.ground[2], -3.4f);
  EXPECT_FLOAT_EQ(map.ground[4], 32.767f);
  EXPECT_FLOAT_EQ(map.ground[5], -32.767f);

  auto bad = [&](auto change) {
    io::msg::Image copy = image;
    change(copy);
    return error_of([&] { decode_ground_truth_bev(copy, grid, "lidar_front", "f.mcap: offset 9", &map); });
  };
  EXPECT_NE(bad([](auto& i) { i.data.resize(20); }).find("data: expected 24 bytes"), std::string::npos);
  EXPECT_NE(bad([](auto& i) { i.step = 8; }).find("step: expected >= 12"), std::string::npos);
  EXPECT_NE(bad([](auto& i) { i.data[2] = 6; }).find("cell (0, 0): label"), std::string::npos);    // class 6
  EXPECT_NE(bad([](auto& i) { i.data[6] = 16; }).find("cell (0, 1): label"), std::string::npos);   // 16: no such bit
  EXPECT_NE(bad([](auto& i) { i.data[11] = 0x80; }).find("cell (0, 2): label"), std::string::npos);  // negative
}

// On a simulated loading sequence: the pretraining cloud is SampleAssembler's
// cloud, returns well above the labelled ground lie in occupied cells, and
// ground returns sit on the labelled ground.
TEST(GroundTruthBev, SimulatedRecordingAgreesWithItsLidar) {
  sensvla::testing::TempDir dir;
  sim::SimOptions o;
  o.scenario = "loading";
  o.duration_s = 7;
  o.seed = 11;
  o.faults = false;
  const auto result = sim::simulate_sequence(o, 0, dir.file("seq.mcap"));
  auto recording = std::make_shared<const Recording>(load_recording(result.path));
  DataConfig config;
  const SequenceIndex seq = index_recording(*recording, config);
  ASSERT_GT(seq.kept.size(), 20u);
  auto index = std::make_shared<const BevIndex>(index_ground_truth_bev(result.path));
  ASSERT_GT(index->stamps.size(), 50u);

  BevSampleAssembler bev(recording, index, config);
  SampleAssembler full(recording, config);
  const LabelGrid grid = tiny_grid();
  int64_t above = 0, above_in_occupied = 0;
  std::vector<double> ground_error;
  for (size_t i = 0; i < seq.kept.size(); i += seq.kept.size() / 4) {
    const int64_t t0 = seq.kept[i];
    const int64_t map = bev_map_for(*index, t0, seconds_ns(0.2));
    ASSERT_GE(map, 0);
    EXPECT_LE(t0 - index->stamps[map], seconds_ns(0.11));
    std::vector<float> points;
    BevLabelMap labels;
    bev.assemble(t0, map, grid, &points, &labels);
    Sample sample;
    sample.t0_ns = t0;
    full.assemble(t0, &sample);
    ASSERT_EQ(points, sample.points) << "t0 " << t0;
    for (size_t p = 0; p + 5 <= points.size(); p += 5) {
      const int c = static_cast<int>(std::floor((points[p] - grid.x_min) / grid.cell));
      const int r = static_cast<int>(std::floor((points[p + 1] - grid.y_min) / grid.cell));
      if (c < 0 || r < 0 || c >= grid.width || r >= grid.height) continue;
      const size_t k = size_t(r) * grid.width + c;
      if (!labels.valid[k]) continue;
      const double dz = points[p + 2] - labels.ground[k];
      if (dz > 1.0) ++above, above_in_occupied += labels.occupancy[k];
      if (!labels.occupancy[k] && std::abs(dz) < 0.5) ground_error.push_back(std::abs(dz));
    }
  }
  ASSERT_GT(above, 500) << "the scene should show the pile and the dump target";
  EXPECT_GT(static_cast<double>(above_in_occupied) / above, 0.9) << above_in_occupied << " of " << above;
  ASSERT_GT(ground_error.size(), 1000u);
  std::nth_element(ground_error.begin(), ground_error.begin() + ground_error.size() / 2, ground_error.end());
  EXPECT_LT(ground_error[ground_error.size() / 2], 0.1) << "median |z - labelled ground| of ground returns, m";
}

}  // namespace
}  // namespace sensvla::data
