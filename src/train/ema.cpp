// EMA of the trainable weights (see ema.h).
#include "train/ema.h"

#include <algorithm>

#include <torch/torch.h>

#include "core/error.h"

namespace sensvla::train {

Ema::Ema(std::vector<std::string> names, std::vector<torch::Tensor> params, double decay)
    : names_(std::move(names)), params_(std::move(params)), decay_(decay) {
  if (names_.size() != params_.size()) throw_internal("Ema: names and parameters differ in count");
  if (!(decay_ >= 0.0 && decay_ < 1.0)) throw_internal("Ema: decay must be in [0, 1)");
  torch::NoGradGuard no_grad;
  for (const auto& p : params_) shadows_.push_back(p.detach().to(torch::kFloat32).clone());
}

double Ema::current_decay() const {
  return std::min(decay_, (1.0 + double(updates_)) / (10.0 + double(updates_)));
}

void Ema::update() {
  torch::NoGradGuard no_grad;
  const double d = current_decay();
  for (size_t i = 0; i < params_.size(); ++i) shadows_[i].mul_(d).add_(params_[i].detach().to(torch::kFloat32), 1.0 - d);
  ++updates_;
}

void Ema::swap() {
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < params_.size(); ++i) {
    auto live = params_[i].detach().to(torch::kFloat32).clone();
    params_[i].copy_(shadows_[i]);
    shadows_[i] = live;
  }
}

std::vector<std::pair<std::string, torch::Tensor>> Ema::state_tensors() const {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (size_t i = 0; i < names_.size(); ++i) out.emplace_back("ema/" + names_[i], shadows_[i]);
  return out;
}

void Ema::load_state(const std::map<std::string, torch::Tensor>& tensors, int64_t updates, const std::string& where) {
  torch::NoGradGuard no_grad;
  for (size_t i = 0; i < names_.size(); ++i) {
    auto it = tensors.find("ema/" + names_[i]);
    if (it == tensors.end()) throw_bad_input(where + ": missing EMA tensor 'ema/" + names_[i] + "'");
    if (it->second.sizes() != shadows_[i].sizes())
      throw_bad_input(where + ": EMA tensor 'ema/" + names_[i] + "' has shape " + c10::str(it->second.sizes()) +
                      ", expected " + c10::str(shadows_[i].sizes()));
    shadows_[i].copy_(it->second);
  }
  updates_ = updates;
}

}  // namespace sensvla::train
