// From the dataset to the Policy API: a data::Sample (physical units, as
// SampleAssembler builds it) becomes a policy::Observation, with the camera
// views resized the way the checkpoint's trainer resized them, after the
// checks that the checkpoint and the recordings agree. The evaluator and
// `viz` share these (and the closed-loop runtime is meant to), so every tool
// feeds a checkpoint what training fed it and refuses data the checkpoint
// was not trained for.
//
// The training resize is read from state.json, "trainer": {"image_width",
// "image_height"} (written by `sensvla train --image-width/--image-height`);
// a checkpoint without them saw the views as recorded. Torch-free.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>

#include "core/config.h"
#include "core/norm_stats.h"
#include "data/recording.h"
#include "data/sample.h"
#include "policy/policy.h"

namespace sensvla::policy {

struct ViewSize {
  int width = 0, height = 0;  // 0 x 0: keep the recorded size
  bool resizes() const { return width > 0 && height > 0; }
};

// The resize recorded in a checkpoint's state.json document; `where` (the
// file) starts the BadInput message for a malformed or one-sided entry.
ViewSize training_view_size(const nlohmann::json& state_json, const std::string& where);

// Resizes both views in place (data::resize_images) when `size` resizes.
void prepare_views(data::Sample& sample, const ViewSize& size);

// The sample as an observation: views (absent when the sample has none),
// cloud, s(t0), the L history states (oldest first) and the prompt.
// BadInput for a normalised sample (the Policy API takes physical units) or
// a history that is not (L, 20).
Observation observation_from_sample(const data::Sample& sample);

// The first statistic (mean or std of a component) where a checkpoint's
// saved normalisation statistics and the data's training-split statistics
// differ beyond rounding, e.g. "norm_stats.action.vx.mean: checkpoint 1.2,
// data 1.3"; "" when they agree (the checkpoint was trained on this data
// and split).
std::string norm_stats_difference(const NormStats& checkpoint, const NormStats& data);

// Median period of the recording's /vehicle/command stamps in Hz; 0 with
// fewer than two ticks.
double command_rate_hz(const data::Recording& recording);

// BadInput naming the recording when its command rate differs from the
// checkpoint's data.control_hz by more than 5 % (the chunk and history
// strides are counted in ticks, so another rate means other time spans).
void check_control_rate(const data::Recording& recording, const DataConfig& config, const std::string& checkpoint);

}  // namespace sensvla::policy
