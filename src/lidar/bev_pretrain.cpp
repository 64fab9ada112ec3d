// BEV pretraining head, loss, metrics and training step (see bev_pretrain.h).
#include "lidar/bev_pretrain.h"

#include <torch/torch.h>

#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/torch_compat.h"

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
  if (l.valid.defined()) {
    expect(l.valid, "valid");
    if (l.valid.scalar_type() != torch::kBool) throw_bad_input("BEV labels: valid: expected bool");
  }
}

// [b, H, W] bool: the cells loss and metrics read.
torch::Tensor valid_cells(const BevLabels& l) {
  return l.valid.defined() ? l.valid : torch::ones(l.occupancy.sizes(), l.occupancy.options().dtype(torch::kBool));
}

// Every BatchNorm of a module tree, 1-d and 2-d, through one interface.
struct NormRef {
  torch::nn::BatchNormOptions* options;
  std::function<void()> reset;
};
std::vector<NormRef> batch_norms(torch::nn::Module& root) {
  std::vector<NormRef> out;
  for (const auto& m : root.modules(/*include_self=*/true)) {
    if (auto* n = m->as<nn::BatchNorm1d>()) out.push_back({&n->options, [n] { n->reset_running_stats(); }});
    if (auto* n = m->as<nn::BatchNorm2d>()) out.push_back({&n->options, [n] { n->reset_running_stats(); }});
  }
  return out;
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
  auto valid = valid_cells(l);                        // [b, H, W]
  auto occupied = (l.occupancy > 0.5).logical_and(valid);
  auto occupancy = torch::zeros({}, p.occupancy.options()), cls = torch::zeros({}, p.cls.options()),
       height = torch::zeros({}, p.height.options());
  if (valid.any().item<bool>()) {
    occupancy = torch::binary_cross_entropy_with_logits(p.occupancy.index({valid}),
                                                        l.occupancy.index({valid}).to(p.occupancy.dtype()));
    height = torch::smooth_l1_loss(p.height.index({valid}), l.height.index({valid}).to(p.height.dtype()),
                                   at::Reduction::Mean, 0.1);
  }
  if (occupied.any().item<bool>()) {
    auto logits = p.cls.permute({0, 2, 3, 1}).index({occupied});  // [n, K + 1]
    cls = torch::cross_entropy_loss(logits, l.cls.index({occupied}));
  }
  loss.total = w.occupancy * occupancy + w.cls * cls + w.height * height;
  loss.occupancy = occupancy.item<double>();
  loss.cls = cls.item<double>();
  loss.height = height.item<double>();
  return loss;
}

BevMetrics::BevMetrics(int64_t classes)
    : classes_(classes),
      intersection_(classes + 1, 0.0),
      union_(classes + 1, 0.0),
      label_cells_(classes + 1, 0.0),
      predicted_cells_(classes + 1, 0.0) {}

void BevMetrics::add(const BevPrediction& p, const BevLabels& l) {
  check_labels(p, l);
  torch::NoGradGuard no_grad;
  auto valid = valid_cells(l).cpu();
  auto pred = predicted_class(p).cpu().masked_select(valid);  // [n] over valid cells
  auto truth = l.cls.cpu().masked_select(valid);
  auto occ_pred = p.occupancy.cpu().masked_select(valid) > 0, occ_true = l.occupancy.cpu().masked_select(valid) > 0.5;
  intersection_[0] += (occ_pred & occ_true).sum().item<double>();
  union_[0] += (occ_pred | occ_true).sum().item<double>();
  for (int64_t c = 1; c <= classes_; ++c) {
    auto a = pred == c, b = truth == c;
    intersection_[c] += (a & b).sum().item<double>();
    union_[c] += (a | b).sum().item<double>();
    predicted_cells_[c] += a.sum().item<double>();
    label_cells_[c] += b.sum().item<double>();
  }
  auto error = (p.height.cpu().masked_select(valid) - l.height.cpu().masked_select(valid)).abs();
  height_abs_sum_ += error.sum().item<double>();
  cells_ += static_cast<double>(error.numel());
  occupied_cells_ += occ_true.sum().item<double>();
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
  return cells_ > 0 ? height_abs_sum_ / cells_ : std::numeric_limits<double>::quiet_NaN();
}

BevPretrainer::BevPretrainer(const LidarConfig& config, int64_t classes, double lr, int64_t head_hidden)
    : pillariser_(config) {
  encoder = PointPillarsEncoder(config);
  head = BevHead(encoder->shape().channels, classes, head_hidden);
  std::vector<torch::Tensor> params = encoder->parameters();
  for (const auto& p : head->parameters()) params.push_back(p);
  optimizer_ = std::make_unique<torch::optim::AdamW>(params, torch::optim::AdamWOptions(lr).weight_decay(1e-4));
}

std::vector<std::pair<std::string, torch::Tensor>> BevPretrainer::state() const {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  auto module = [&](const std::string& prefix, const torch::nn::Module& m) {
    for (const auto& p : m.named_parameters(true)) out.emplace_back(prefix + p.key(), p.value().detach().clone());
    for (const auto& b : m.named_buffers(true)) out.emplace_back(prefix + b.key(), b.value().detach().clone());
  };
  module("encoder.", *encoder);
  module("head.", *head);
  const auto& states = optimizer_->state();
  int64_t i = 0;
  for (const auto& group : optimizer_->param_groups()) {
    for (const auto& p : group.params()) {
      auto it = states.find(compat::optimizer_state_key(states, p));
      const std::string key = "adamw." + std::to_string(i++) + ".";
      if (it == states.end()) continue;  // not stepped yet
      const auto& st = static_cast<const torch::optim::AdamWParamState&>(*it->second);
      out.emplace_back(key + "exp_avg", st.exp_avg().clone());
      out.emplace_back(key + "exp_avg_sq", st.exp_avg_sq().clone());
      out.emplace_back(key + "step", torch::tensor(st.step(), torch::kInt64));
    }
  }
  return out;
}

void BevPretrainer::load_state(const std::map<std::string, torch::Tensor>& tensors, const std::string& file) {
  auto get = [&](const std::string& name, const torch::Tensor& like) {
    auto it = tensors.find(name);
    if (it == tensors.end()) throw_bad_input(file + ": missing tensor '" + name + "'");
    if (it->second.sizes() != like.sizes())
      throw_bad_input(file + ": tensor '" + name + "': expected " + c10::str(like.sizes()) + ", found " +
                      c10::str(it->second.sizes()));
    return it->second;
  };
  torch::NoGradGuard no_grad;
  auto module = [&](const std::string& prefix, torch::nn::Module& m) {
    for (auto& p : m.named_parameters(true)) p.value().copy_(get(prefix + p.key(), p.value()));
    for (auto& b : m.named_buffers(true)) b.value().copy_(get(prefix + b.key(), b.value()));
  };
  module("encoder.", *encoder);
  module("head.", *head);
  auto& states = optimizer_->state();
  int64_t i = 0;
  for (auto& group : optimizer_->param_groups()) {
    for (auto& p : group.params()) {
      const std::string key = "adamw." + std::to_string(i++) + ".";
      if (!tensors.count(key + "step")) continue;
      auto st = std::make_unique<torch::optim::AdamWParamState>();
      st->step(tensors.at(key + "step").item<int64_t>());
      st->exp_avg(get(key + "exp_avg", p).clone());
      st->exp_avg_sq(get(key + "exp_avg_sq", p).clone());
      states[compat::optimizer_state_key(states, p)] = std::move(st);
    }
  }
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

void BevPretrainer::set_lr(double lr) {
  for (auto& group : optimizer_->param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
}

void BevPretrainer::init_height_bias(double z) {
  torch::NoGradGuard no_grad;
  head->out->bias[head->classes + 2].fill_(z);
}

void BevPretrainer::recalibrate_batchnorm(const CloudSource& next) {
  std::vector<NormRef> norms = batch_norms(*encoder);
  for (const auto& n : batch_norms(*head)) norms.push_back(n);
  std::vector<c10::optional<double>> momentum;
  for (auto& n : norms) {
    momentum.push_back(n.options->momentum());
    n.options->momentum(c10::nullopt);  // cumulative average over the batches below
    n.reset();
  }
  torch::NoGradGuard no_grad;
  encoder->train();
  head->train();
  torch::Tensor points, batch_index;
  int64_t batch_size = 0;
  int64_t batches = 0;
  for (; next(points, batch_index, batch_size); ++batches)
    head->forward(encoder->forward(pillariser_.run(points, batch_index, batch_size)));
  for (size_t i = 0; i < norms.size(); ++i) norms[i].options->momentum(momentum[i]);
  if (batches == 0) throw_internal("recalibrate_batchnorm: no batch (the running statistics were reset)");
}

}  // namespace sensvla::lidar
