// The closed-loop runtime's observation at a tick, from a live recording,
// by the lines that build a recorded sample for evaluation:
//
//   data::LiveRecording --decide_live (data/sync.h)--> can t0 be served yet?
//     --SampleAssembler::assemble (no action chunk: there is no future)--> Sample
//     --prepare_views, observation_from_sample (observation.h)--> Observation
//
// so a model is served what it was trained on (issue 31, no train/serve
// skew). The views are resized to the checkpoint's training size; masks
// (no-cam, no-bev) are not applied here: the policy's Ablation does that
// from the runtime's mode. Torch-free; one builder per thread (it keeps its
// assembler, bound to the last recording it was given, and its buffers).
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/config.h"
#include "data/assembler.h"
#include "data/live_recording.h"
#include "data/sample.h"
#include "policy/observation.h"
#include "policy/policy.h"

namespace sensvla::policy {

class LiveObservationBuilder {
 public:
  // `with_lidar` false: no cloud (the baseline model loads no lidar).
  LiveObservationBuilder(DataConfig config, ViewSize view_size, bool with_lidar);
  ~LiveObservationBuilder();

  // The observation at t0 from what `live` holds now. False, with a
  // one-line reason in *why_not (may be null), when it cannot support one
  // yet: calibration incomplete, no camera frame, too little history or no
  // recent odometry/IMU/joints (decide_live's rules), no lidar_front sweep
  // yet to place the cloud (with lidar), or a message that fails to decode
  // at assembly. Never throws for such conditions; *out is left as it was.
  [[nodiscard]] bool build(const data::LiveRecording& live, int64_t t0_ns, Observation* out, std::string* why_not);

  // The sample behind the last observation built (physical units, views resized).
  const data::Sample& sample() const { return sample_; }
  // Stage times accumulated over the builds.
  const data::StageTimes& times() const { return times_; }

 private:
  std::string refusal(const data::Recording& r, int64_t t0) const;

  DataConfig config_;
  ViewSize view_size_;
  bool with_lidar_;
  std::unique_ptr<data::SampleAssembler> assembler_;
  data::Sample sample_;
  data::StageTimes times_;
};

}  // namespace sensvla::policy
