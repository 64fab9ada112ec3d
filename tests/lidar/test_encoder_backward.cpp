// The PointPillars backbone's gradients in float32 — Conv2d and
// ConvTranspose2d backward through LibTorch's CPU kernels (oneDNN on
// LibTorch 1.13), which BEV pretraining relies on — against the same module
// in float64, where LibTorch uses its own reference convolution. LibTorch
// 1.13's oneDNN Conv1d backward returned garbage weight gradients for small
// shapes (docs/train.md), so the 2-D path is checked here on the tiny and
// paper grids' layer shapes, in training mode (BatchNorm batch statistics).
#include <gtest/gtest.h>

#include <torch/torch.h>

#include "core/config.h"
#include "lidar/encoder.h"
#include "test_util.h"

namespace sensvla::lidar {
namespace {

struct Grads {
  std::map<std::string, torch::Tensor> params;
  torch::Tensor input;
};

Grads backbone_grads(const LidarConfig& config, torch::Dtype dtype, int64_t ny, int64_t nx) {
  torch::manual_seed(3);
  Backbone2d backbone(config);
  backbone->to(dtype);
  backbone->train();
  torch::manual_seed(4);
  auto canvas = torch::randn({2, config.pfn_channels, ny, nx}, torch::kFloat64).relu().to(dtype).requires_grad_();
  auto out = backbone(canvas);
  torch::manual_seed(5);
  auto weights = torch::randn(out.sizes(), torch::kFloat64).to(dtype);
  (out * weights).sum().backward();
  Grads g;
  for (const auto& p : backbone->named_parameters()) g.params[p.key()] = p.value().grad().to(torch::kFloat64);
  g.input = canvas.grad().to(torch::kFloat64);
  return g;
}

void expect_close(const Grads& a, const Grads& b) {
  ASSERT_EQ(a.params.size(), b.params.size());
  for (const auto& [name, g] : b.params) {
    const double scale = g.abs().max().item<double>();
    ASSERT_GT(scale, 0) << name;
    const double diff = (a.params.at(name) - g).abs().max().item<double>();
    EXPECT_LT(diff, 1e-4 * scale) << name << ": |float32 - float64| " << diff << " of " << scale;
  }
  const double scale = b.input.abs().max().item<double>();
  EXPECT_LT((a.input - b.input).abs().max().item<double>(), 1e-4 * scale) << "input gradient";
}

TEST(EncoderBackward, TinyBackboneFloat32GradientsMatchFloat64) {
  torch::set_num_threads(1);
  Config c = load_config(sensvla::testing::source_path("configs/tiny.toml"));
  // The tiny grid (128 x 64 pillars) at half size keeps the float64 reference quick.
  expect_close(backbone_grads(c.lidar, torch::kFloat32, 32, 64), backbone_grads(c.lidar, torch::kFloat64, 32, 64));
}

TEST(EncoderBackward, PaperBackboneLayerShapesFloat32GradientsMatchFloat64) {
  torch::set_num_threads(1);
  Config c = load_config(sensvla::testing::source_path("configs/sensvla-2b.toml"));
  // The paper's channel counts and strides on a small canvas.
  expect_close(backbone_grads(c.lidar, torch::kFloat32, 32, 32), backbone_grads(c.lidar, torch::kFloat64, 32, 32));
}

}  // namespace
}  // namespace sensvla::lidar
