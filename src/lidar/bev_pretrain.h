// Pretraining pieces of the BEV encoder that need no dataset: the light
// decoder head on B, the loss, the metrics and one training step over an
// in-memory batch. `sensvla pretrain-bev` (bev_pretrain_run.h) feeds them
// the simulator's /ground_truth/bev maps resampled by data/bev_labels.h.
//
// Labels live on B's grid (H x W, each label cell = `stride` x `stride`
// pillars), in the lidar_front frame at t0, label cell (r, c) centred at
// x = x_min + (c + 0.5) * pillar_size * stride, y likewise with r:
//   occupancy [b, H, W] float 0/1 (something > 0.3 m above the bare ground);
//   cls       [b, H, W] int64, 0 = background, 1..K the object classes;
//   height    [b, H, W] float metres: the bare-ground z in lidar_front (what
//             the simulator's map holds; terrain, ramps, the tunnel floor),
//             read on every valid cell;
//   valid     [b, H, W] bool, or undefined for "every cell": cells that have
//             ground truth (a map moved to t0 may not cover the whole grid).
// Loss and metrics read valid cells only. The head predicts, per cell: one
// occupancy logit, K + 1 class logits (background included), one height.
//
// Legend: b batch, C_B BEV channels, H x W the BEV map, K object classes.
#pragma once

#include <torch/nn/module.h>
#include <torch/nn/modules/container/sequential.h>
#include <torch/nn/modules/conv.h>
#include <torch/nn/pimpl.h>
#include <torch/optim/adamw.h>

#include <functional>
#include <map>
#include <string>
#include <utility>
#include <memory>
#include <vector>

#include "lidar/encoder.h"
#include "lidar/pillars.h"

namespace sensvla::lidar {

struct BevLabels {
  torch::Tensor occupancy;  // [b, H, W] float 0/1
  torch::Tensor cls;        // [b, H, W] int64 in [0, K]
  torch::Tensor height;     // [b, H, W] float, bare-ground z
  torch::Tensor valid;      // [b, H, W] bool, or undefined = all valid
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
  double occupancy = 1.0;  // BCE over valid cells
  double cls = 1.0;        // cross-entropy over occupied valid cells
  double height = 1.0;     // smooth L1 (beta 0.1 m) over valid cells
};

struct BevLoss {
  torch::Tensor total;  // [] differentiable
  double occupancy = 0, cls = 0, height = 0;
};

// Shapes checked (one line naming the field). Terms without a cell to read
// are 0: cls when no valid cell is occupied, every term when none is valid.
BevLoss bev_loss(const BevPrediction& prediction, const BevLabels& labels, const BevLossWeights& weights = {});

// Accumulates IoU per class and the height error over batches, valid cells
// only. A cell is predicted as class c >= 1 when its occupancy probability
// is > 0.5 and c is its best non-background class; otherwise background.
class BevMetrics {
 public:
  explicit BevMetrics(int64_t classes);
  void add(const BevPrediction& prediction, const BevLabels& labels);
  // IoU of class c in 1..K over everything added; NaN when c never occurs
  // in either the prediction or the labels.
  double iou(int64_t c) const;
  double occupancy_iou() const;
  // Mean |predicted - true height| over valid cells, metres.
  double height_mae() const;
  // Valid cells added, and how many of them are occupied in the labels.
  double cells() const { return cells_; }
  double occupied_cells() const { return occupied_cells_; }
  // Valid cells of class c (1..K) in the labels and in the prediction.
  double label_cells(int64_t c) const { return label_cells_.at(c); }
  double predicted_cells(int64_t c) const { return predicted_cells_.at(c); }
  int64_t classes() const { return classes_; }

 private:
  int64_t classes_;
  std::vector<double> intersection_, union_;  // index 0: occupancy, c: class c
  std::vector<double> label_cells_, predicted_cells_;
  double height_abs_sum_ = 0;
  double cells_ = 0, occupied_cells_ = 0;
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

  void set_lr(double lr);
  // Starts the height output at `z` (e.g. the mean ground z of the data): the
  // bare ground sits metres below the lidar, which AdamW's ~lr-sized steps on
  // a zero bias would take thousands of steps to reach.
  void init_height_bias(double z);
  // Precise BatchNorm: re-estimates every running mean / variance of the
  // encoder and the head as the plain average over the clouds `next` fills
  // in (until it returns false), at the current weights, and restores the
  // momentum afterwards. The frozen encoder runs in eval mode, so these
  // statistics, not the training batches', are what the policy sees.
  using CloudSource = std::function<bool(torch::Tensor& points, torch::Tensor& batch_index, int64_t& batch_size)>;
  void recalibrate_batchnorm(const CloudSource& next);

  // Everything a resumed run needs, by name: "encoder.*" and "head.*"
  // (parameters and BatchNorm buffers) and, per optimised parameter i in
  // order, "adamw.<i>.exp_avg", "adamw.<i>.exp_avg_sq", "adamw.<i>.step".
  std::vector<std::pair<std::string, torch::Tensor>> state() const;
  // Restores state(); a missing tensor or another shape is a BadInput naming `file` and the key.
  void load_state(const std::map<std::string, torch::Tensor>& tensors, const std::string& file);

  PointPillarsEncoder encoder{nullptr};
  BevHead head{nullptr};
  BevLossWeights weights;
  BevPrediction last_prediction;  // of the last step (training mode), detached

 private:
  Pillariser pillariser_;
  std::unique_ptr<torch::optim::AdamW> optimizer_;
};

}  // namespace sensvla::lidar
