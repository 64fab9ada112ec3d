// BEV pretraining pieces: metrics on hand-made maps with known IoU and
// height error (with and without a validity mask), the loss at its analytic
// values, and the training step overfitting a few synthetic scenes (boxes
// and walls whose label maps are computed exactly from their footprints).
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <array>
#include <cmath>
#include <cstring>
#include <random>

#include "lidar/bev_pretrain.h"
#include "lidar_test_util.h"
#include "test_util.h"

namespace sensvla::lidar {
namespace {

using testing::small_lidar_config;

TEST(BevPretrain, MetricsOnKnownMaps) {
  // One 1 x 2 x 3 map, K = 2. Truth: classes [[1, 1, 0], [2, 2, 0]].
  BevLabels labels{torch::tensor({1.0f, 1.0f, 0.0f, 1.0f, 1.0f, 0.0f}).view({1, 2, 3}),
                   torch::tensor({1, 1, 0, 2, 2, 0}, torch::kInt64).view({1, 2, 3}),
                   torch::tensor({1.0f, 2.0f, 0.0f, 3.0f, 4.0f, 0.0f}).view({1, 2, 3}), {}};
  // Prediction: [[1, 0, 1], [2, 1, 0]] (cell (0, 1) unoccupied).
  auto occupied = torch::tensor({5.0f, -5.0f, 5.0f, 5.0f, 5.0f, -5.0f}).view({1, 2, 3});
  auto best = torch::tensor({1, 1, 1, 2, 1, 1}, torch::kInt64).view({1, 2, 3});
  auto cls = torch::nn::functional::one_hot(best, 3).permute({0, 3, 1, 2}).to(torch::kFloat32) * 4.0;
  BevPrediction prediction{occupied, cls, torch::tensor({1.5f, 0.0f, 9.0f, 3.0f, 3.0f, 9.0f}).view({1, 2, 3})};
  BevMetrics metrics(2);
  metrics.add(prediction, labels);
  EXPECT_DOUBLE_EQ(metrics.iou(1), 1.0 / 4.0);  // pred {00, 02, 11}, truth {00, 01}
  EXPECT_DOUBLE_EQ(metrics.iou(2), 1.0 / 2.0);  // pred {10}, truth {10, 11}
  EXPECT_DOUBLE_EQ(metrics.occupancy_iou(), 3.0 / 5.0);
  EXPECT_DOUBLE_EQ(metrics.height_mae(), (0.5 + 2 + 9 + 0 + 1 + 9) / 6.0);  // every cell
  EXPECT_DOUBLE_EQ(metrics.cells(), 6);
  EXPECT_DOUBLE_EQ(metrics.occupied_cells(), 4);
  metrics.add(prediction, labels);  // accumulating the same batch keeps the ratios
  EXPECT_DOUBLE_EQ(metrics.iou(1), 1.0 / 4.0);
  EXPECT_NE(sensvla::testing::error_of([&] { metrics.iou(3); }).find("class 3"), std::string::npos);

  // Column 2 without ground truth: it counts nowhere.
  labels.valid = torch::tensor({true, true, false, true, true, false}).view({1, 2, 3});
  BevMetrics masked(2);
  masked.add(prediction, labels);
  EXPECT_DOUBLE_EQ(masked.iou(1), 1.0 / 3.0);  // pred {00, 11}, truth {00, 01}
  EXPECT_DOUBLE_EQ(masked.iou(2), 1.0 / 2.0);  // pred {10}, truth {10, 11}
  EXPECT_DOUBLE_EQ(masked.occupancy_iou(), 3.0 / 4.0);
  EXPECT_DOUBLE_EQ(masked.height_mae(), (0.5 + 2 + 0 + 1) / 4.0);
  EXPECT_DOUBLE_EQ(masked.cells(), 4);
}

TEST(BevPretrain, LossAtAnalyticValues) {
  BevLabels labels{torch::tensor({1.0f, 0.0f}).view({1, 1, 2}), torch::tensor({1, 0}, torch::kInt64).view({1, 1, 2}),
                   torch::tensor({2.0f, 0.0f}).view({1, 1, 2}), {}};
  // Zero logits: BCE = log 2 per cell; CE over K + 1 = 3 classes = log 3.
  BevPrediction prediction{torch::zeros({1, 1, 2}), torch::zeros({1, 3, 1, 2}), torch::tensor({1.0f, 7.0f}).view({1, 1, 2})};
  auto loss = bev_loss(prediction, labels);
  EXPECT_NEAR(loss.occupancy, std::log(2.0), 1e-6);
  EXPECT_NEAR(loss.cls, std::log(3.0), 1e-6);  // only the occupied cell
  EXPECT_NEAR(loss.height, (0.95 + 6.95) / 2, 1e-6);  // smooth L1, beta 0.1, errors 1 and 7 m (every cell)
  EXPECT_NEAR(loss.total.item<double>(), std::log(2.0) + std::log(3.0) + 3.95, 1e-5);
  // Without ground truth in the second cell only the first one counts.
  labels.valid = torch::tensor({true, false}).view({1, 1, 2});
  loss = bev_loss(prediction, labels);
  EXPECT_NEAR(loss.height, 0.95, 1e-6);
  EXPECT_NEAR(loss.total.item<double>(), std::log(2.0) + std::log(3.0) + 0.95, 1e-5);
  labels.valid = torch::zeros({1, 1, 2}, torch::kBool);
  EXPECT_EQ(bev_loss(prediction, labels).total.item<double>(), 0.0);
  BevLabels wrong = labels;
  wrong.height = torch::zeros({1, 2, 2});
  EXPECT_NE(sensvla::testing::error_of([&] { bev_loss(prediction, wrong); }).find("height: expected"),
            std::string::npos);
  wrong = labels;
  wrong.valid = torch::ones({1, 1, 2});
  EXPECT_NE(sensvla::testing::error_of([&] { bev_loss(prediction, wrong); }).find("valid: expected bool"),
            std::string::npos);
}

// A scene: ground at z = -1.5 everywhere (the height label), one box
// (class 1) and one wall (class 2) on whole label cells, so the label map is
// exactly their footprints.
struct Scene {
  std::vector<std::array<float, 5>> points;
  BevLabels labels;
};

Scene make_scene(const LidarConfig& c, int64_t stride, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(0.02f, 0.98f);
  const int64_t h = c.grid_y() / stride, w = c.grid_x() / stride;
  const float cell = static_cast<float>(c.pillar_size * stride);
  Scene s;
  s.labels = {torch::zeros({h, w}), torch::zeros({h, w}, torch::kInt64), torch::full({h, w}, -1.5f), {}};
  auto fill = [&](int64_t r0, int64_t r1, int64_t c0, int64_t c1, int64_t cls, float top, int per_cell) {
    for (int64_t r = r0; r < r1; ++r) {
      for (int64_t k = c0; k < c1; ++k) {
        s.labels.occupancy[r][k] = 1.0f;
        s.labels.cls[r][k] = cls;
        for (int i = 0; i < per_cell; ++i) {
          float x = static_cast<float>(c.x_min) + (k + u(rng)) * cell, y = static_cast<float>(c.y_min) + (r + u(rng)) * cell;
          // Walls return along their height, boxes mostly from the top.
          float z = cls == 2 ? -1.5f + (top + 1.5f) * u(rng) : (i % 2 ? top : -1.5f + (top + 1.5f) * u(rng));
          s.points.push_back({x, y, z, cls == 2 ? 0.8f : 0.3f, 0.1f});
        }
      }
    }
  };
  for (int64_t r = 0; r < h; ++r) {
    for (int64_t k = 0; k < w; ++k) {
      for (int i = 0; i < 2; ++i) {
        s.points.push_back({static_cast<float>(c.x_min) + (k + u(rng)) * cell,
                            static_cast<float>(c.y_min) + (r + u(rng)) * cell, -1.5f, 0.1f, 0.2f});
      }
    }
  }
  int64_t br = 2 + rng() % (h - 7), bc = 2 + rng() % (w - 10);
  fill(br, br + 4, bc, bc + 5, 1, 0.5f + 0.1f * static_cast<float>(rng() % 10), 8);
  int64_t wr = rng() % 2 ? 0 : h - 1, wc = rng() % (w / 2);
  fill(wr, wr + 1, wc, wc + w / 2, 2, 2.0f, 8);
  return s;
}

TEST(BevPretrain, TrainingStepOverfitsSyntheticScenes) {
  torch::manual_seed(0);
  auto config = small_lidar_config(8, 2048);
  const int64_t batch = 4, stride = bev_shape(config).stride;
  std::vector<torch::Tensor> clouds, ids, occ, cls, height;
  for (int64_t b = 0; b < batch; ++b) {
    auto s = make_scene(config, stride, 100 + b);
    auto pts = torch::empty({static_cast<int64_t>(s.points.size()), 5});
    std::memcpy(pts.data_ptr<float>(), s.points.data(), s.points.size() * sizeof(float) * 5);
    clouds.push_back(pts);
    ids.push_back(torch::full({pts.size(0)}, b, torch::kInt64));
    occ.push_back(s.labels.occupancy);
    cls.push_back(s.labels.cls);
    height.push_back(s.labels.height);
  }
  auto points = torch::cat(clouds), index = torch::cat(ids);
  BevLabels labels{torch::stack(occ), torch::stack(cls), torch::stack(height), {}};
  BevPretrainer trainer(config, 2, 1e-2, 16);
  BevLoss first = trainer.step(points, index, batch, labels), last;
  for (int i = 0; i < 250; ++i) last = trainer.step(points, index, batch, labels);
  EXPECT_LT(last.total.item<double>(), 0.2 * first.total.item<double>());
  // Metrics of the last training forward (batch statistics in BatchNorm):
  // overfitting is about what the step learned, not about how far the
  // running statistics (momentum 0.01) have caught up after 250 steps.
  BevMetrics metrics(2);
  metrics.add(trainer.last_prediction, labels);
  EXPECT_GT(metrics.iou(1), 0.8) << "box IoU";
  EXPECT_GT(metrics.iou(2), 0.8) << "wall IoU";
  EXPECT_LT(metrics.height_mae(), 0.3) << "metres";
  // The eval-mode prediction runs and has the label shapes.
  auto eval = trainer.predict(points, index, batch);
  EXPECT_EQ(eval.cls.sizes(), (std::vector<int64_t>{batch, 3, labels.cls.size(1), labels.cls.size(2)}));
}

}  // namespace
}  // namespace sensvla::lidar
