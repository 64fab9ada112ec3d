// AdamW (see adamw.h). The update follows PyTorch's decoupled form, in the
// same order of operations, so it matches torch::optim::AdamW:
//   p <- p * (1 - lr * wd)
//   m <- b1 m + (1 - b1) g          v <- b2 v + (1 - b2) g^2
//   p <- p - lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)
#include "train/adamw.h"

#include <cmath>
#include <set>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "core/error.h"

namespace sensvla::train {

AdamW::AdamW(std::vector<ParamGroup> groups, AdamWOptions options)
    : groups_(std::move(groups)), options_(options) {
  std::set<std::string> seen;
  for (const auto& g : groups_) {
    if (g.names.size() != g.params.size())
      throw_internal("AdamW: group '" + g.name + "' has " + std::to_string(g.names.size()) + " names for " +
                     std::to_string(g.params.size()) + " parameters");
    std::vector<Slot> slots;
    for (size_t i = 0; i < g.params.size(); ++i) {
      if (!seen.insert(g.names[i]).second) throw_internal("AdamW: parameter '" + g.names[i] + "' is in two groups");
      auto zeros = torch::zeros_like(g.params[i], g.params[i].options().dtype(torch::kFloat32));
      slots.push_back({zeros, zeros.clone(), 0});
    }
    slots_.push_back(std::move(slots));
    frozen_[g.name] = false;
  }
}

const ParamGroup& AdamW::group(const std::string& name) const {
  for (const auto& g : groups_)
    if (g.name == name) return g;
  throw_internal("AdamW: no parameter group '" + name + "'");
}

void AdamW::set_frozen(const std::string& name, bool frozen) {
  group(name);
  frozen_[name] = frozen;
}

bool AdamW::frozen(const std::string& name) const { return frozen_.at(name); }

double AdamW::current_lr(const std::string& name, double lr_factor) const {
  return frozen(name) ? 0.0 : group(name).lr * lr_factor;
}

void AdamW::step(double lr_factor) {
  torch::NoGradGuard no_grad;
  const double b1 = options_.beta1, b2 = options_.beta2;
  for (size_t gi = 0; gi < groups_.size(); ++gi) {
    const ParamGroup& g = groups_[gi];
    if (frozen_[g.name]) continue;
    const double lr = g.lr * lr_factor;
    for (size_t i = 0; i < g.params.size(); ++i) {
      torch::Tensor p = g.params[i];
      if (!p.grad().defined()) continue;
      Slot& s = slots_[gi][i];
      s.steps += 1;
      torch::Tensor grad = p.grad().to(torch::kFloat32);
      p.mul_(1.0 - lr * g.weight_decay);
      s.exp_avg.mul_(b1).add_(grad, 1.0 - b1);
      s.exp_avg_sq.mul_(b2).addcmul_(grad, grad, 1.0 - b2);
      const double bias1 = 1.0 - std::pow(b1, double(s.steps));
      const double bias2 = 1.0 - std::pow(b2, double(s.steps));
      auto denom = (s.exp_avg_sq.sqrt() / std::sqrt(bias2)).add_(options_.eps);
      auto update = s.exp_avg / denom * (lr / bias1);
      p.sub_(update.to(p.scalar_type()));
    }
  }
}

void AdamW::zero_grad() {
  for (auto& g : groups_)
    for (auto& p : g.params)
      if (p.grad().defined()) p.mutable_grad() = torch::Tensor();
}

std::vector<std::pair<std::string, torch::Tensor>> AdamW::state_tensors() const {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (size_t gi = 0; gi < groups_.size(); ++gi)
    for (size_t i = 0; i < groups_[gi].names.size(); ++i) {
      out.emplace_back("exp_avg/" + groups_[gi].names[i], slots_[gi][i].exp_avg);
      out.emplace_back("exp_avg_sq/" + groups_[gi].names[i], slots_[gi][i].exp_avg_sq);
    }
  return out;
}

nlohmann::json AdamW::state_json() const {
  nlohmann::json groups = nlohmann::json::array();
  for (size_t gi = 0; gi < groups_.size(); ++gi) {
    nlohmann::json steps = nlohmann::json::object();
    for (size_t i = 0; i < groups_[gi].names.size(); ++i) steps[groups_[gi].names[i]] = slots_[gi][i].steps;
    groups.push_back({{"name", groups_[gi].name},
                      {"lr", groups_[gi].lr},
                      {"weight_decay", groups_[gi].weight_decay},
                      {"frozen", frozen_.at(groups_[gi].name)},
                      {"steps", steps}});
  }
  return {{"beta1", options_.beta1}, {"beta2", options_.beta2}, {"eps", options_.eps}, {"groups", groups}};
}

void AdamW::load_state(const std::map<std::string, torch::Tensor>& tensors, const nlohmann::json& state,
                       const std::string& where) {
  const auto& groups = state.at("groups");
  if (!groups.is_array() || groups.size() != groups_.size())
    throw_bad_input(where + ": optimizer state has " + std::to_string(groups.size()) + " parameter groups, the model " +
                    std::to_string(groups_.size()));
  for (size_t gi = 0; gi < groups_.size(); ++gi) {
    const auto& gj = groups[gi];
    const ParamGroup& g = groups_[gi];
    if (gj.at("name").get<std::string>() != g.name)
      throw_bad_input(where + ": optimizer group " + std::to_string(gi) + " is '" + gj.at("name").get<std::string>() +
                      "', expected '" + g.name + "'");
    const auto& steps = gj.at("steps");
    if (steps.size() != g.names.size())
      throw_bad_input(where + ": optimizer group '" + g.name + "' has state for " + std::to_string(steps.size()) +
                      " parameters, the model " + std::to_string(g.names.size()));
    for (size_t i = 0; i < g.names.size(); ++i) {
      const std::string& name = g.names[i];
      if (!steps.contains(name)) throw_bad_input(where + ": no optimizer state for parameter '" + name + "'");
      Slot& s = slots_[gi][i];
      for (auto [key, dst] : {std::pair{"exp_avg/", &s.exp_avg}, std::pair{"exp_avg_sq/", &s.exp_avg_sq}}) {
        auto it = tensors.find(key + name);
        if (it == tensors.end()) throw_bad_input(where + ": missing tensor '" + key + name + "'");
        if (it->second.sizes() != dst->sizes())
          throw_bad_input(where + ": tensor '" + key + name + "' has shape " + c10::str(it->second.sizes()) +
                          ", expected " + c10::str(dst->sizes()));
        dst->copy_(it->second);
      }
      s.steps = steps.at(name).get<int64_t>();
    }
    frozen_[g.name] = gj.at("frozen").get<bool>();
  }
}

}  // namespace sensvla::train
