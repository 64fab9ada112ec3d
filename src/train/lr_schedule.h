// Learning-rate schedule of the training recipe (SPEC §6): linear warm-up
// over the first fraction of the optimizer steps, then cosine decay to zero
// at the last step. Returns a factor that multiplies each parameter group's
// base learning rate. Torch-free.
#pragma once

#include <cstdint>

namespace sensvla::train {

struct LrSchedule {
  int64_t total_steps = 1;       // optimizer steps of the whole run (after accumulation)
  double warmup_fraction = 0.05;

  int64_t warmup_steps() const;
  // Factor for the update made at `step` (0-based): (step + 1) / W during
  // warm-up, so the first update is not wasted at lr 0; then
  // 0.5 (1 + cos(pi * (step - W) / (T - W))), which is 1 right after warm-up
  // and reaches 0 at step T (one past the last update).
  double factor(int64_t step) const;
};

// Optimizer steps at the start of a run of `total_steps` during which LoRA
// stays frozen: round(share * total_steps), so the paper's 1 epoch of 30
// (share 1/30) freezes 133 of 4,000 steps as it froze 1 of 30 epochs.
int64_t lora_frozen_steps(double share, int64_t total_steps);

}  // namespace sensvla::train
