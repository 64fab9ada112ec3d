// Pretraining pieces of the BEV encoder that need no dataset: the light
// decoder head on B, the loss, the metrics and one training step over an
// in-memory batch. `sensvla pretrain-bev` (written with the dataset
// pipeline) feeds these from the simulator's /ground_truth/bev maps.
//
// Labels live on B's grid (H x W, each label cell = `stride` x `stride`
// pillars), in the lidar_front frame, label cell (r, c) centred at
// x = x_min + (c + 0.5) * pillar_size * stride, y likewise with r:
//   occupancy [b, H, W] float 0/1;
//   cls       [b, H, W] int64, 0 = background, 1..K the object classes;
//   height    [b, H, W] float metres (top of the object above z = 0 of
//             lidar_front), read only where occupancy is 1.
// The head predicts, per cell: one occupancy logit, K + 1 class logits
// (background included), one height.
//
// Legend: b batch, C_B BEV channels, H x W the BEV map, K object classes.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/pimpl.h>
#include <torch/optim/adamw.h>

#include <memory>
#include <vector>

#include "lidar/encoder.h"
#include "lidar/pillars.h"

namespace sensvla::lidar {

struct BevLabels {
  torch::Tensor occupancy;  // [b, H, W] float 0/1
  torch::Tensor cls;        // [b, H, W] int64 in [0, K]
  torch::Tensor height;     // [b, H, W] float
};

struct BevPrediction {
  torch::Tensor occupancy;  // [b, H, W] logits
  torch::Tensor cls;        // [b, K + 1, H, W] logits
  torch::Tensor height;     // [b, H, W] metres
};

// Conv3x3(C_B -> hidden) + BN + ReLU, then a 1x1 conv to 1 + (K + 1) + 1 maps.
struct BevHeadImpl : torch::nn::Module {
  BevHeadImpl(int64_t bev_channels, int64_t classes, int64_t hidden);
  BevPrediction forward(const torch::Tensor& bev);  // bev [b, C_B, H, W]

  int64_t classes = 0;  // K
  torch::nn::Sequential trunk{nullptr};
  torch::nn::Conv2d out{nullptr};  // [K + 3, hidden, 1, 1]
};
TORCH_MODULE(BevHead);

struct BevLossWeights {
  double occupancy = 1.0;  // BCE over every cell
  double cls = 1.0;        // cross-entropy over occupied cells
  double height = 1.0;     // smooth L1 (beta 0.1 m) over occupied cells
};

struct BevLoss {
  torch::Tensor total;  // [] differentiable
  double occupancy = 0, cls = 0, height = 0;
};

// Shapes checked (one line naming the field); empty occupied set -> 0 for cls and height.
BevLoss bev_loss(const BevPrediction& prediction, const BevLabels& labels, const BevLossWeights& weights = {});

// Accumulates IoU per class and the height error over batches. A cell is
// predicted as class c >= 1 when its occupancy probability is > 0.5 and c is
// its best non-background class; otherwise background.
class BevMetrics {
 public:
  explicit BevMetrics(int64_t classes);
  void add(const BevPrediction& prediction, const BevLabels& labels);
  // IoU of class c in 1..K over everything added; NaN when c never occurs
  // in either the prediction or the labels.
  double iou(int64_t c) const;
  double occupancy_iou() const;
  // Mean |predicted - true height| over cells occupied in the labels, metres.
  double height_mae() const;
  int64_t classes() const { return classes_; }

 private:
  int64_t classes_;
  std::vector<double> intersection_, union_;  // index 0: occupancy, c: class c
  double height_abs_sum_ = 0;
  double height_cells_ = 0;
};

// Encoder + head trained together on in-memory batches.
class BevPretrainer {
 public:
  BevPretrainer(const LidarConfig& config, int64_t classes, double lr = 1e-3, int64_t head_hidden = 32);
  // points [N, 5], batch_index [N] (or undefined for one sample), labels on
  // B's grid -> the loss of this step (after the optimiser update).
  BevLoss step(const torch::Tensor& points, const torch::Tensor& batch_index, int64_t batch_size,
               const BevLabels& labels);
  // Eval-mode prediction for metrics.
  BevPrediction predict(const torch::Tensor& points, const torch::Tensor& batch_index, int64_t batch_size);

  PointPillarsEncoder encoder{nullptr};
  BevHead head{nullptr};
  BevLossWeights weights;
  BevPrediction last_prediction;  // of the last step (training mode), detached

 private:
  Pillariser pillariser_;
  std::unique_ptr<torch::optim::AdamW> optimizer_;
};

}  // namespace sensvla::lidar
