// The PointPillars encoder up to the BEV map B (design/pointpillars.md):
// pillar feature net -> scatter to the canvas -> SECOND 3-block backbone ->
// SECOND-FPN deblocks concatenated in level order.
//
// Module names equal OpenPCDet's state-dict keys (vfe.pfn_layers.0.linear,
// backbone_2d.blocks.{i}.{j}, backbone_2d.deblocks.{i}.{j}), so its
// checkpoints load through the same table as ours (encoder_io.h).
//
// Frozen means: no parameter requires grad and every BatchNorm stays in eval
// mode even when a parent module calls train(), so a policy training step
// leaves the encoder bit-identical.
//
// Legend: P pillars, M points per pillar, F = 11 decorated features,
// C PFN channels, b batch, ny x nx the pillar grid, C_B BEV channels
// (sum of upsample_filters), H x W the BEV map (grid / common stride).
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/batchnorm.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>

#include <vector>

#include "core/config.h"
#include "lidar/pillars.h"

namespace sensvla::lidar {

// Linear(no bias) -> BatchNorm1d(eps 1e-3, momentum 0.01) -> ReLU -> max over
// the pillar's real points. Only real points reach BatchNorm (its batch
// statistics never see padding) and only they enter the max.
struct PfnLayerImpl : torch::nn::Module {
  PfnLayerImpl(int64_t in_features, int64_t channels);
  // features [P, M, F], num_points [P] -> [P, C]
  torch::Tensor forward(const torch::Tensor& features, const torch::Tensor& num_points);

  torch::nn::Linear linear{nullptr};      // weight [C, F]
  torch::nn::BatchNorm1d norm{nullptr};   // [C]
};
TORCH_MODULE(PfnLayer);

struct PillarVfeImpl : torch::nn::Module {
  PillarVfeImpl(int64_t in_features, int64_t channels);
  torch::Tensor forward(const torch::Tensor& features, const torch::Tensor& num_points);  // -> [P, C]
  torch::nn::ModuleList pfn_layers{nullptr};  // one PfnLayer
};
TORCH_MODULE(PillarVfe);

// SECOND backbone with the SECOND-FPN neck.
struct Backbone2dImpl : torch::nn::Module {
  explicit Backbone2dImpl(const LidarConfig& config);
  // canvas [b, C, ny, nx] -> one map per level, each [b, upsample_filters[i], H, W], level order.
  std::vector<torch::Tensor> levels(const torch::Tensor& canvas);
  // canvas [b, C, ny, nx] -> B [b, C_B, H, W]: the levels concatenated along channels.
  torch::Tensor forward(const torch::Tensor& canvas);

  torch::nn::ModuleList blocks{nullptr};    // Sequential(ZeroPad2d, Conv, BN, ReLU, [Conv, BN, ReLU] x L_i)
  torch::nn::ModuleList deblocks{nullptr};  // Sequential(ConvTranspose2d(k = s = u_i), BN, ReLU)
};
TORCH_MODULE(Backbone2d);

struct BevShape {
  int64_t channels = 0;  // C_B
  int64_t height = 0;    // H = ny / stride
  int64_t width = 0;     // W = nx / stride
  int64_t stride = 0;    // pillar cells per BEV cell
};

// The BEV shape a config gives; BadInput (naming lidar.*) when the levels
// cannot meet at one resolution or the grid is not a multiple of the strides.
BevShape bev_shape(const LidarConfig& config);

struct PointPillarsEncoderImpl : torch::nn::Module {
  explicit PointPillarsEncoderImpl(const LidarConfig& config);

  // Pillars (any batch) -> B [b, C_B, H, W], b = pillars.batch_size.
  torch::Tensor forward(const Pillars& pillars);
  // pillar features [P, C], coords [P, 3] (b, iy, ix) -> canvas [b, C, ny, nx];
  // pillar i lands at canvas[b_i, :, iy_i, ix_i], empty cells are zero.
  torch::Tensor scatter(const torch::Tensor& features, const torch::Tensor& coords, int64_t batch_size) const;

  // Stops gradients and pins BatchNorm to eval mode (see the file comment).
  void freeze();
  bool frozen() const { return frozen_; }
  void train(bool on = true) override;

  const LidarConfig& config() const { return config_; }
  const BevShape& shape() const { return shape_; }

  PillarVfe vfe{nullptr};
  Backbone2d backbone_2d{nullptr};

 private:
  LidarConfig config_;
  BevShape shape_;
  bool frozen_ = false;
};
TORCH_MODULE(PointPillarsEncoder);

}  // namespace sensvla::lidar
