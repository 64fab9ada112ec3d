// Exponential moving average of the trainable weights (SPEC §6): validation
// and the `best/` checkpoint use it. The decay warms up as
// min(decay, (1 + n) / (10 + n)) after n updates, so a short run (the tiny
// demo trains for a few hundred steps) is not dominated by its random
// initialisation, while long runs reach the configured decay (0.999) after
// about 10 000 updates.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include <torch/types.h>

namespace sensvla::train {

class Ema {
 public:
  // Tracks `params` (live tensors, updated in place by the optimizer).
  Ema(std::vector<std::string> names, std::vector<torch::Tensor> params, double decay);

  double current_decay() const;  // the decay the next update() will use
  void update();                 // shadow = d * shadow + (1 - d) * param
  // Exchanges live weights and shadows: call once to evaluate with the EMA
  // weights, again to put the training weights back.
  void swap();
  int64_t updates() const { return updates_; }

  // "ema/<name>" tensors, and the loader's inverse (strict on names/shapes).
  std::vector<std::pair<std::string, torch::Tensor>> state_tensors() const;
  void load_state(const std::map<std::string, torch::Tensor>& tensors, int64_t updates, const std::string& where);

 private:
  std::vector<std::string> names_;
  std::vector<torch::Tensor> params_;
  std::vector<torch::Tensor> shadows_;  // fp32 copies, same shapes as params_
  double decay_;
  int64_t updates_ = 0;
};

}  // namespace sensvla::train
