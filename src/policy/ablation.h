// The SPEC §7 robustness ablations that are modality masks, as one small
// torch-free value shared by the model, the Policy API and the evaluator.
// (`img-blur` changes the pixels before the model and is the evaluator's.)
#pragma once

#include <string>

namespace sensvla::policy {

struct Ablation {
  bool no_cam = false;         // both views removed: no image tokens at all
  bool no_bev = false;         // every BEV token masked
  bool no_state_hist = false;  // the history tokens masked
};

// "full" | "no-cam" | "no-bev" | "no-state-hist"; BadInput otherwise.
Ablation parse_ablation(const std::string& name);

}  // namespace sensvla::policy
