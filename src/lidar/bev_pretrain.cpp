// BEV pretraining head, loss, metrics and training step (see bev_pretrain.h).
#include "lidar/bev_pretrain.h"

#include <torch/torch.h>

#include <cmath>
#include <limits>

#include "core/error.h"

namespace sensvla::lidar {
namespace {

namespace nn = torch::nn;

void check_labels(const BevPrediction& p, const BevLabels& l) {
  auto expect = [&](const torch::Tensor& t, const char* name) {
    if (!t.defined() || t.sizes() != p.occupancy.sizes()) {
      throw_bad_input(std::string("BEV labels: ") + name + ": expected " + c10::str(p.occupancy.sizes()) +
                      ", got " + (t.defined() ? c10::str(t.sizes()) : std::string("none")));
    }
  };
  expect(l.occupancy, "occupancy");
  expect(l.cls, "cls");
  expect(l.height, "height");
  if (l.cls.scalar_type() != torch::kInt64) throw_bad_input("BEV labels: cls: expected int64");
}

// Predicted class per cell: best object class where occupied, else 0.
torch::Tensor predicted_class(const BevPrediction& p) {
  auto best = p.cls.slice(1, 1).argmax(1) + 1;  // [b, H, W]
  return torch::where(p.occupancy > 0, best, torch::zeros_like(best));
}

}  // namespace

BevHeadImpl::BevHeadImpl(int64_t bev_channels, int64_t classes_, int64_t hidden) : classes(classes_) {
  trunk = register_module(
      "trunk", nn::Sequential(nn::Conv2d(nn::Conv2dOptions(bev_channels, hidden, 3).padding(1).bias(false)),
                              nn::BatchNorm2d(nn::BatchNorm2dOptions(hidden).eps(1e-3).momentum(0.01)), nn::ReLU()));
  out = register_module("out", nn::Conv2d(nn::Conv2dOptions(hidden, classes + 3, 1)));
}

BevPrediction BevHeadImpl::forward(const torch::Tensor& bev) {
  auto y = out(trunk->forward(bev));  // [b, K + 3, H, W]
  return {y.select(1, 0), y.slice(1, 1, classes + 2), y.select(1, classes + 2)};
}

BevLoss bev_loss(const BevPrediction& p, const BevLabels& l, const BevLossWeights& w) {
  check_labels(p, l);
  BevLoss loss;
  auto occupancy = torch::binary_cross_entropy_with_logits(p.occupancy, l.occupancy.to(p.occupancy.dtype()));
  auto occupied = l.occupancy > 0.5;  // [b, H, W]
  auto cls = torch::zeros({}, p.cls.options()), height = torch::zeros({}, p.height.options());
  if (occupied.any().item<bool>()) {
    auto logits = p.cls.permute({0, 2, 3, 1}).index({occupied});  // [n, K + 1]
    cls = torch::cross_entropy_loss(logits, l.cls.index({occupied}));
    height = torch::smooth_l1_loss(p.height.index({occupied}), l.height.index({occupied}).to(p.height.dtype()),
                                   at::Reduction::Mean, 0.1);
  }
  loss.total = w.occupancy * occupancy + w.cls * cls + w.height * height;
  loss.occupancy = occupancy.item<double>();
  loss.cls = cls.item<double>();
  loss.height = height.item<double>();
  return loss;
}

BevMetrics::BevMetrics(int64_t classes)
    : classes_(classes), intersection_(classes + 1, 0.0), union_(classes + 1, 0.0) {}

void BevMetrics::add(const BevPrediction& p, const BevLabels& l) {
  check_labels(p, l);
  torch::NoGradGuard no_grad;
  auto pred = predicted_class(p).cpu();
  auto truth = l.cls.cpu();
  auto occ_pred = p.occupancy.cpu() > 0, occ_true = l.occupancy.cpu() > 0.5;
  intersection_[0] += (occ_pred & occ_true).sum().item<double>();
  union_[0] += (occ_pred | occ_true).sum().item<double>();
  for (int64_t c = 1; c <= classes_; ++c) {
    auto a = pred == c, b = truth == c;
    intersection_[c] += (a & b).sum().item<double>();
    union_[c] += (a | b).sum().item<double>();
  }
  auto error = (p.height.cpu() - l.height.cpu()).abs().masked_select(occ_true);
  height_abs_sum_ += error.sum().item<double>();
  height_cells_ += static_cast<double>(error.numel());
}

double BevMetrics::iou(int64_t c) const {
  if (c < 1 || c > classes_) throw_bad_input("BEV metrics: class " + std::to_string(c) + " outside 1.." +
                                             std::to_string(classes_));
  return union_[c] > 0 ? intersection_[c] / union_[c] : std::numeric_limits<double>::quiet_NaN();
}

double BevMetrics::occupancy_iou() const {
  return union_[0] > 0 ? intersection_[0] / union_[0] : std::numeric_limits<double>::quiet_NaN();
}

double BevMetrics::height_mae() const {
  return height_cells_ > 0 ? height_abs_sum_ / height_cells_ : std::numeric_limits<double>::quiet_NaN();
}

BevPretrainer::BevPretrainer(const LidarConfig& config, int64_t classes, double lr, int64_t head_hidden)
    : pillariser_(config) {
  encoder = PointPillarsEncoder(config);
  head = BevHead(encoder->shape().channels, classes, head_hidden);
  std::vector<torch::Tensor> params = encoder->parameters();
  for (const auto& p : head->parameters()) params.push_back(p);
  optimizer_ = std::make_unique<torch::optim::AdamW>(params, torch::optim::AdamWOptions(lr).weight_decay(1e-4));
}

BevLoss BevPretrainer::step(const torch::Tensor& points, const torch::Tensor& batch_index, int64_t batch_size,
                            const BevLabels& labels) {
  encoder->train();
  head->train();
  auto pillars = pillariser_.run(points, batch_index, batch_size);
  auto prediction = head->forward(encoder->forward(pillars));
  auto loss = bev_loss(prediction, labels, weights);
  last_prediction = {prediction.occupancy.detach(), prediction.cls.detach(), prediction.height.detach()};
  optimizer_->zero_grad();
  loss.total.backward();
  optimizer_->step();
  return loss;
}

BevPrediction BevPretrainer::predict(const torch::Tensor& points, const torch::Tensor& batch_index,
                                     int64_t batch_size) {
  torch::NoGradGuard no_grad;
  encoder->eval();
  head->eval();
  return head->forward(encoder->forward(pillariser_.run(points, batch_index, batch_size)));
}

}  // namespace sensvla::lidar
