// AdamW with named parameter groups (SPEC §6: expert + BEV heads, BEV
// resampler, LoRA; each with its own learning rate), decoupled weight decay,
// per-parameter step counts (a group that starts training late, like LoRA
// after epoch 1, gets its own bias correction), and a state that saves to
// and loads from safetensors by parameter name so a resumed run continues
// bit-exactly.
//
// Written out rather than using torch::optim::AdamW because its state is
// keyed by tensor address, not by name, and its serialisation format is
// torch's archive; tests check this implementation against
// torch::optim::AdamW update for update.
#pragma once

#include <map>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>
#include <torch/types.h>

namespace sensvla::train {

struct ParamGroup {
  std::string name;              // "expert", "bev_resampler", "lora", ...
  double lr = 1e-5;              // base learning rate (the schedule scales it)
  double weight_decay = 1e-3;
  std::vector<std::string> names;      // parameter names, same order as params
  std::vector<torch::Tensor> params;   // leaf tensors with requires_grad
};

struct AdamWOptions {
  double beta1 = 0.9, beta2 = 0.999;
  double eps = 1e-8;
};

class AdamW {
 public:
  AdamW(std::vector<ParamGroup> groups, AdamWOptions options = {});

  // One update of every parameter that has a gradient and whose group is not
  // frozen; lr = group.lr * lr_factor. Parameters without a gradient keep
  // their moments and step count.
  void step(double lr_factor);
  void zero_grad();  // sets gradients to undefined
  void set_frozen(const std::string& group, bool frozen);
  bool frozen(const std::string& group) const;

  const std::vector<ParamGroup>& groups() const { return groups_; }
  const ParamGroup& group(const std::string& name) const;
  double current_lr(const std::string& group, double lr_factor) const;

  // State as tensors "exp_avg/<param>", "exp_avg_sq/<param>" and a JSON of
  // per-parameter step counts and hyper-parameters.
  std::vector<std::pair<std::string, torch::Tensor>> state_tensors() const;
  nlohmann::json state_json() const;
  // Strict: every parameter's state must be present with its shape, groups
  // and parameter names must match; `where` names the checkpoint in errors.
  void load_state(const std::map<std::string, torch::Tensor>& tensors, const nlohmann::json& state,
                  const std::string& where);

 private:
  struct Slot {
    torch::Tensor exp_avg, exp_avg_sq;  // same shape as the parameter, fp32
    int64_t steps = 0;
  };
  std::vector<ParamGroup> groups_;
  std::vector<std::vector<Slot>> slots_;  // [group][param]
  std::map<std::string, bool> frozen_;
  AdamWOptions options_;
};

}  // namespace sensvla::train
