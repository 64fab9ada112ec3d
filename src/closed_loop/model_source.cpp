// The checkpoint chunk source (see chunk_source.h): the observation at the
// request's tick built from the runtime's live recording by the dataset's
// own code (policy/live_observation.h), the mode's masks as the ablation the
// model was evaluated with, rtc's prefix as the flow solve's guidance.
#include <algorithm>

#include <nlohmann/json.hpp>

#include "closed_loop/chunk_source.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "data/live_recording.h"
#include "policy/live_observation.h"
#include "policy/observation.h"
#include "policy/policy.h"

namespace sensvla::loop {
namespace {

class ModelSource final : public ChunkSource {
 public:
  ModelSource(const std::string& dir, const std::string& device)
      : policy_(policy::Policy::load(dir, device)),
        views_(read_views(dir)),
        builder_(policy_.config().data, views_, policy_.uses_lidar()) {}

  std::string name() const override { return policy_.uses_lidar() ? "sensvla" : "baseline"; }
  bool uses_lidar() const override { return policy_.uses_lidar(); }
  const DataConfig& data_config() const override { return policy_.config().data; }

  bool prepare(const runtime::InferenceRequest& request, const data::LiveRecording& live, std::string* why) override {
    prepared_ = builder_.build(live, request.obs_stamp_ns, &observation_, why);
    return prepared_;
  }

  bool act(const runtime::InferenceRequest& request, runtime::Chunk* out, std::string* why) override {
    if (!prepared_) {
      if (why) *why = "no observation prepared";
      return false;
    }
    prepared_ = false;
    policy::Ablation ablation;
    ablation.no_cam = request.input.mask_cameras;
    ablation.no_bev = request.input.mask_bev && policy_.uses_lidar();
    policy::Guidance guidance;
    if (request.guided && request.prefix_steps > 0) {
      const int steps = static_cast<int>(policy_.config().data.chunk_length);
      guidance.prefix_steps = std::min(request.prefix_steps, steps);
      // The frozen rows, then the plan's continuation as the soft steps' targets.
      const int rows = std::min({request.prefix_rows, steps, guidance.prefix_steps + guidance.soft_steps});
      guidance.prefix.clear();
      for (int k = 0; k < rows; ++k)
        for (double v : request.prefix[k]) guidance.prefix.push_back(static_cast<float>(v));
    }
    const policy::ActionChunk chunk = policy_.act(observation_, ablation, guidance);
    out->obs_stamp_ns = request.obs_stamp_ns;
    out->arrival_ns = -1;
    out->steps = static_cast<int>(std::min<int64_t>(chunk.steps, runtime::kMaxChunkSteps));
    for (int k = 0; k < out->steps; ++k)
      for (int j = 0; j < runtime::kActionSize; ++j) out->actions[k][j] = chunk.at(k, j);
    return true;
  }

 private:
  static policy::ViewSize read_views(const std::string& dir) {
    const std::string path = dir + "/state.json";
    const auto json = nlohmann::json::parse(read_file(path), nullptr, false);
    if (json.is_discarded()) throw_bad_input(path + ": not valid JSON");
    return policy::training_view_size(json, path);
  }

  policy::Policy policy_;
  policy::ViewSize views_;
  policy::LiveObservationBuilder builder_;
  policy::Observation observation_;
  bool prepared_ = false;
};

}  // namespace

std::unique_ptr<ChunkSource> make_model_source(const std::string& checkpoint_dir, const std::string& device) {
  return std::make_unique<ModelSource>(checkpoint_dir, device);
}

}  // namespace sensvla::loop
