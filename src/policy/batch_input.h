// Turns a collated data::Batch (z-space state, history and actions, raw
// RGB views, the fused cloud) into the policy's ModelInput: each present
// view through the Qwen3-VL preprocessing, each prompt through the VLA
// prompt builder with its views' grids, tensors moved to the model's
// device. The same steps Policy::act does for one observation, batched;
// the trainer and the evaluator feed the model through it.
#pragma once

#include <torch/types.h>

#include "data/loader.h"
#include "policy/model.h"
#include "text/tokenizer.h"

namespace sensvla::policy {

// `batch` must be normalised (z-space). The baseline's input carries no
// points, so the lidar never reaches it.
ModelInput model_input(const data::Batch& batch, const text::Tokenizer& tokenizer, PolicyModelImpl& model);

}  // namespace sensvla::policy
