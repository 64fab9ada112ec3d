// The qualitative pictures' drawing (eval/qualitative.h) on hand-made
// scenes, judged pixel by pixel against positions and colours computed here
// from the documented conventions: BEV column = (y_max - y) * ppm, row =
// (x_max - x) * ppm in lidar_front; the ego path is the running sum of
// (dx, dy) in base_link, moved into lidar_front by the extrinsics; heights
// are above the base_link ground plane; camera panels are whole-factor
// nearest-neighbour enlargements of the views. Plus the sample-id parser,
// the rollout errors and the Sample -> Observation conversion.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "eval/metrics.h"
#include "policy/observation.h"
#include "eval/qualitative.h"
#include "test_util.h"

namespace sensvla::eval {
namespace {

using viz::Color;

BevStyle test_style() {
  BevStyle s;
  s.x_min = -10, s.x_max = 30, s.y_min = -10, s.y_max = 10;
  s.pixels_per_metre = 10;
  s.height_lo = 0, s.height_hi = 3, s.height_cut = 4.5;
  return s;
}

// A lidar 2 m ahead of the joint, 1.5 m up, turned by `yaw` about z.
data::Pose lidar_mount(double yaw) { return {data::quat_from_yaw(yaw), {2.0, 0.0, 1.5}}; }

// Constant (dx, dy) per step for A = 10 steps; other components arbitrary.
std::vector<float> straight_chunk(float dx, float dy) {
  std::vector<float> c;
  for (int k = 0; k < 10; ++k) c.insert(c.end(), {1.0f, 0.1f, dx, dy, 0.0f, 0.0f});
  return c;
}

// Canvas pixel of a base_link ground point, computed by hand: rotate and
// translate into lidar_front with the inverse mount, then the BEV mapping.
std::pair<int, int> expected_pixel(const SampleLayout& l, const BevStyle& s, double yaw, double bx, double by) {
  const double tx = bx - 2.0, ty = by;  // subtract the mount's translation
  const double lx = std::cos(yaw) * tx + std::sin(yaw) * ty, ly = -std::sin(yaw) * tx + std::cos(yaw) * ty;
  return {l.bev_x + static_cast<int>(std::floor((s.y_max - ly) * s.pixels_per_metre)),
          l.bev_y + static_cast<int>(std::floor((s.x_max - lx) * s.pixels_per_metre))};
}

TEST(QualitativeDraw, TruePathIsGreenAtItsMetricPixels) {
  for (double yaw : {0.0, 0.3}) {
    SampleScene scene;
    scene.lidar_in_base = lidar_mount(yaw);
    scene.truth = straight_chunk(1.0f, 0.5f);
    SampleLayout l;
    const viz::Canvas c = render_sample(scene, test_style(), &l);
    for (int k = 1; k <= 10; ++k) {
      const auto [x, y] = expected_pixel(l, test_style(), yaw, 1.0 * k, 0.5 * k);
      EXPECT_EQ(c.pixel(x, y), kTruthColor) << "yaw " << yaw << " step " << k << " at " << x << "," << y;
    }
    // The detail panel shows the same path at its own, larger scale.
    const BevStyle& d = l.detail;
    EXPECT_GT(d.pixels_per_metre, test_style().pixels_per_metre);
    SampleLayout at_detail = l;
    at_detail.bev_x = l.detail_x, at_detail.bev_y = l.detail_y;
    for (int k = 1; k <= 10; ++k) {
      const auto [x, y] = expected_pixel(at_detail, d, yaw, 1.0 * k, 0.5 * k);
      EXPECT_EQ(c.pixel(x, y), kTruthColor) << "detail, yaw " << yaw << " step " << k;
    }
    // The mirror image (y -> -y) of the far end carries no path.
    const auto [mx, my] = expected_pixel(l, test_style(), yaw, 10.0, -5.0);
    EXPECT_FALSE(c.pixel(mx, my) == kTruthColor);
  }
}

TEST(QualitativeDraw, PredictedPathIsRedAndBothShowInTheirOwnPlaces) {
  SampleScene scene;
  scene.lidar_in_base = lidar_mount(0);
  scene.truth = straight_chunk(1.0f, 0.0f);
  scene.predicted = straight_chunk(0.8f, -0.6f);
  SampleLayout l;
  const viz::Canvas c = render_sample(scene, test_style(), &l);
  for (int k = 2; k <= 10; ++k) {
    const auto [tx, ty] = expected_pixel(l, test_style(), 0, 1.0 * k, 0);
    const auto [px, py] = expected_pixel(l, test_style(), 0, 0.8 * k, -0.6 * k);
    EXPECT_EQ(c.pixel(tx, ty), kTruthColor) << k;
    EXPECT_EQ(c.pixel(px, py), kPredictedColor) << k;
  }
  // Both paths and the machine fit the detail panel with 2 m to spare.
  const BevStyle& d = l.detail;
  EXPECT_LE(d.x_min, -2.0 - 3.2 - 2.0 + 1e-9);  // rear of the machine, in lidar_front
  EXPECT_GE(d.x_max, 10.0 - 2.0 + 2.0 - 1e-9);  // end of the true path
  EXPECT_LE(d.y_min, -6.0 - 2.0 + 1e-9);        // end of the predicted path
  EXPECT_NEAR((d.y_max - d.y_min) * d.pixels_per_metre, kDetailWidth, 1e-6);
}

TEST(QualitativeDraw, PointsLandOnTheirPixelWithTheirHeightColour) {
  const BevStyle s = test_style();
  SampleScene scene;
  scene.lidar_in_base = lidar_mount(0);  // height = z + 1.5
  struct P {
    double x, y, z;
    Color want;
  };
  const std::vector<P> points = {
      {5.05, 2.05, -1.5, kHeightRamp[0]},     // height 0: first anchor
      {15.05, 5.05, -0.75, kHeightRamp[1]},   // 0.75 m = 1/4 of the ramp
      {10.05, -3.05, 0.0, kHeightRamp[2]},    // 1.5 m: the middle
      {20.05, 0.05, 1.5, kHeightRamp[4]},     // 3 m: the last anchor
      {25.05, 4.05, 3.0, kHeightRamp[4]},     // 4.5 m: above the ramp, clamped, still below the cut
      {12.05, -6.05, -2.5, kHeightRamp[0]},   // below ground: clamped to the first anchor
      {8.05, -8.05, -1.125, {55, 100, 220}},  // 0.375 m: halfway between anchors 0 and 1
  };
  for (const auto& p : points)
    scene.points.insert(scene.points.end(), {float(p.x), float(p.y), float(p.z), 1.0f, 0.0f});
  SampleLayout l;
  const viz::Canvas c = render_sample(scene, s, &l);
  EXPECT_EQ(l.points_drawn, static_cast<int>(points.size()));
  for (const auto& p : points) {
    const int col = l.bev_x + static_cast<int>(std::floor((s.y_max - p.y) * 10));
    const int row = l.bev_y + static_cast<int>(std::floor((s.x_max - p.x) * 10));
    EXPECT_EQ(c.pixel(col, row), p.want) << p.x << "," << p.y << "," << p.z;
    // One pixel per point: its neighbours are background or grid.
    EXPECT_FALSE(c.pixel(col + 1, row) == p.want) << p.x;
  }
}

TEST(QualitativeDraw, HigherPointsCoverLowerOnesAndRoofsAreLeftOut) {
  const BevStyle s = test_style();
  SampleScene scene;
  scene.lidar_in_base = lidar_mount(0);
  // Same pixel: a 3 m point listed first, a ground point second; then a roof point at 5 m.
  scene.points = {10.05f, 1.05f, 1.5f, 1, 0, 10.05f, 1.05f, -1.5f, 1, 0, 14.05f, -2.05f, 3.5f, 1, 0};
  SampleLayout l;
  const viz::Canvas c = render_sample(scene, s, &l);
  EXPECT_EQ(l.points_drawn, 2);
  EXPECT_EQ(c.pixel(l.bev_x + int((10 - 1.05) * 10), l.bev_y + int((30 - 10.05) * 10)), kHeightRamp[4]);
  EXPECT_EQ(c.pixel(l.bev_x + int((10 + 2.05) * 10), l.bev_y + int((30 - 14.05) * 10)), kBevBackground);
}

TEST(QualitativeDraw, HeightRampInterpolatesBetweenAnchors) {
  const BevStyle s = test_style();
  EXPECT_EQ(height_color(-1, s), kHeightRamp[0]);
  EXPECT_EQ(height_color(2.25, s), kHeightRamp[3]);
  EXPECT_EQ(height_color(9, s), kHeightRamp[4]);
  const Color mid = height_color(2.625, s);  // halfway between anchors 3 and 4
  EXPECT_EQ(mid, (Color{245, 220, 140}));
}

io::RgbImage pattern(int w, int h, int seed) {
  io::RgbImage img{w, h, std::vector<uint8_t>(size_t(w) * h * 3)};
  for (size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<uint8_t>((i * 37 + seed * 101) % 251);
  return img;
}

TEST(QualitativeDraw, CameraPanelsHoldTheViewsPixelsEnlargedByAWholeFactor) {
  SampleScene scene;
  scene.lidar_in_base = lidar_mount(0);
  scene.views = {pattern(16, 12, 1), pattern(20, 10, 2)};
  SampleLayout l;
  const viz::Canvas c = render_sample(scene, test_style(), &l);
  for (int v = 0; v < 2; ++v) {
    const auto& img = scene.views[static_cast<size_t>(v)];
    const int f = l.view_scale[static_cast<size_t>(v)];
    ASSERT_GE(f, 2) << "small views are enlarged";
    // The whole enlarged panel lies on the canvas, right of the BEV.
    EXPECT_GE(l.view_x[v], l.bev_x + l.bev_width);
    EXPECT_LE(l.view_x[v] + img.width * f, c.width());
    for (int y = 0; y < img.height * f; ++y)
      for (int x = 0; x < img.width * f; ++x) {
        const uint8_t* p = &img.pixels[(size_t(y / f) * img.width + x / f) * 3];
        ASSERT_EQ(c.pixel(l.view_x[v] + x, l.view_y[v] + y), (Color{p[0], p[1], p[2]}))
            << "view " << v << " at " << x << "," << y;
      }
  }
  // The two panels do not overlap.
  EXPECT_GE(l.view_y[1], l.view_y[0] + scene.views[0].height * l.view_scale[0]);
}

TEST(QualitativeDraw, AnAbsentViewLeavesAPlaceholder) {
  SampleScene scene;
  scene.lidar_in_base = lidar_mount(0);
  scene.views[0] = pattern(16, 12, 1);
  SampleLayout l;
  render_sample(scene, test_style(), &l);
  EXPECT_GE(l.view_scale[0], 1);
  EXPECT_EQ(l.view_scale[1], 0);
}

TEST(QualitativeDraw, SequenceChartsPutTruthAndPredictionAtTheirValues) {
  SequenceTrace t;
  t.sequence = "seq";
  t.model = "baseline";
  for (int i = 0; i < 20; ++i) {
    t.t_s.push_back(0.5 * i);
    std::array<double, kActionDim> truth{}, pred{};
    for (int d = 0; d < kActionDim; ++d) truth[size_t(d)] = 1.0 + d, pred[size_t(d)] = 2.0 + d + 0.1 * i;
    t.truth.push_back(truth);
    t.predicted.push_back(pred);
  }
  std::vector<viz::ChartFrame> frames;
  const viz::Canvas c = render_sequence(t, &frames);
  ASSERT_EQ(frames.size(), 6u);
  for (int d = 0; d < kActionDim; ++d) {
    const auto& f = frames[size_t(d)];
    // Inside every chart's plotting area, on its own.
    EXPECT_GE(f.left, 0);
    EXPECT_LE(f.right, c.width());
    const double x = 2.5;  // sample 5
    EXPECT_EQ(c.pixel(int(std::lround(f.px(x))), int(std::lround(f.py(1.0 + d)))), kTruthColor) << d;
    EXPECT_EQ(c.pixel(int(std::lround(f.px(x))), int(std::lround(f.py(2.0 + d + 0.5)))), kPredictedColor) << d;
  }
  // The charts are stacked three high in two columns.
  EXPECT_LT(frames[0].right, frames[1].left);
  EXPECT_LT(frames[0].bottom, frames[2].top);
}

TEST(QualitativeMath, EgoPathAndRolloutErrors) {
  const auto truth = straight_chunk(1.0f, 0.0f), pred = straight_chunk(1.0f, 0.1f);
  const auto path = ego_path(pred);
  ASSERT_EQ(path.size(), 11u);
  EXPECT_DOUBLE_EQ(path[0][0], 0.0);
  EXPECT_NEAR(path[10][0], 10.0, 1e-6);
  EXPECT_NEAR(path[10][1], 1.0, 1e-6);
  const PathErrors e = path_errors(truth, pred);
  EXPECT_NEAR(e.fde, 1.0, 1e-6);
  EXPECT_NEAR(e.ade, 0.55, 1e-6);  // mean of 0.1 k over k = 1..10
}

TEST(QualitativeMath, BevStyleCoversTheEncoderArea) {
  LidarConfig lidar;
  lidar.x_min = -19.2, lidar.x_max = 32.0, lidar.y_min = -12.8, lidar.y_max = 12.8;
  const BevStyle s = bev_style_for(lidar);
  EXPECT_EQ(s.x_max, 32.0);
  EXPECT_EQ(s.pixels_per_metre, 10.0);  // floor(560 / 51.2)
}

TEST(SampleIds, ParseInvertsSampleId) {
  std::string seq;
  int64_t t0 = 0;
  ASSERT_TRUE(parse_sample_id(sample_id("seq_0003", 12400000000), &seq, &t0));
  EXPECT_EQ(seq, "seq_0003");
  EXPECT_EQ(t0, 12400000000);
  ASSERT_TRUE(parse_sample_id(sample_id("a@b", -5), &seq, &t0));
  EXPECT_EQ(seq, "a@b");
  EXPECT_EQ(t0, -5);
  for (const char* bad : {"seq", "@123", "seq@", "seq@12x", "seq@ 12", "seq@+12", "seq@-", "seq@99999999999999999999"})
    EXPECT_FALSE(parse_sample_id(bad, &seq, &t0)) << bad;
}

TEST(Observation, FromSampleCopiesEveryField) {
  data::Sample s;
  s.sequence = "seq";
  s.prompt = "dig";
  s.cameras = {pattern(4, 3, 1), pattern(4, 3, 2)};
  s.points = {1, 2, 3, 4, 0.1f};
  for (int i = 0; i < kStateDim; ++i) s.state[size_t(i)] = float(i);
  for (int k = 0; k < 2 * kStateDim; ++k) s.history.push_back(float(100 + k));
  const policy::Observation o = policy::observation_from_sample(s);
  ASSERT_TRUE(o.front && o.rear);
  EXPECT_EQ(o.front->width, 4);
  EXPECT_EQ(o.front->height, 3);
  EXPECT_EQ(o.rear->pixels, s.cameras[1].pixels);
  EXPECT_EQ(o.points, s.points);
  EXPECT_EQ(o.state[19], 19.0f);
  ASSERT_EQ(o.history.size(), 2u);
  EXPECT_EQ(o.history[1][0], float(100 + kStateDim));
  EXPECT_EQ(o.prompt, "dig");
  s.cameras_present = false;
  EXPECT_FALSE(policy::observation_from_sample(s).front);
  s.normalized = true;
  EXPECT_NE(testing::error_of([&] { policy::observation_from_sample(s); }).find("physical units"), std::string::npos);
}

TEST(Observation, TrainingViewSizeFromStateJson) {
  EXPECT_FALSE(policy::training_view_size(nlohmann::json::object(), "s").resizes());
  const auto j = nlohmann::json::parse(R"({"trainer": {"image_width": 64, "image_height": 48}})");
  EXPECT_EQ(policy::training_view_size(j, "s").width, 64);
  EXPECT_EQ(policy::training_view_size(j, "s").height, 48);
  const auto one_sided = nlohmann::json::parse(R"({"trainer": {"image_width": 64, "image_height": 0}})");
  EXPECT_NE(testing::error_of([&] { policy::training_view_size(one_sided, "ckpt/state.json"); }).find("ckpt/state.json"),
            std::string::npos);
  const auto bad = nlohmann::json::parse(R"({"trainer": {"image_width": "64", "image_height": 48}})");
  EXPECT_NE(testing::error_of([&] { policy::training_view_size(bad, "s"); }).find("trainer.image_width"), std::string::npos);
}

TEST(Observation, NormStatsDifferenceNamesTheComponent) {
  NormStats a;
  a.action.names = {"vx", "steer"};
  a.action.mean = {1, 2};
  a.action.std = {1, 1};
  NormStats b = a;
  EXPECT_EQ(policy::norm_stats_difference(a, b), "");
  b.action.mean[1] = 2.5;
  EXPECT_NE(policy::norm_stats_difference(a, b).find("norm_stats.action.steer.mean"), std::string::npos);
}

}  // namespace
}  // namespace sensvla::eval
