// Cosine schedule with linear warm-up, and LoRA's freeze (see lr_schedule.h).
#include "train/lr_schedule.h"

#include <algorithm>
#include <cmath>

namespace sensvla::train {

int64_t LrSchedule::warmup_steps() const {
  return std::clamp<int64_t>(static_cast<int64_t>(std::llround(warmup_fraction * double(total_steps))), 0,
                             total_steps);
}

double LrSchedule::factor(int64_t step) const {
  const int64_t w = warmup_steps();
  if (step < w) return double(step + 1) / double(w);
  const int64_t decay = total_steps - w;
  if (decay <= 0) return 1.0;
  const double progress = std::clamp(double(step - w) / double(decay), 0.0, 1.0);
  return 0.5 * (1.0 + std::cos(M_PI * progress));
}

int64_t lora_frozen_steps(double share, int64_t total_steps) {
  return std::clamp<int64_t>(static_cast<int64_t>(std::llround(share * double(total_steps))), 0, total_steps);
}

}  // namespace sensvla::train
