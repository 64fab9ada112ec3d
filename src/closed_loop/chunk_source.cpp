// The expert and zero chunk sources (see chunk_source.h); the model source
// is model_source.cpp.
#include "closed_loop/chunk_source.h"

namespace sensvla::loop {
namespace {

class ExpertSource final : public ChunkSource {
 public:
  ExpertSource(std::function<io::msg::LoaderCommand()> command, int steps, double step_s)
      : command_(std::move(command)), steps_(steps), step_s_(step_s) {}
  std::string name() const override { return "expert"; }
  bool uses_lidar() const override { return true; }
  const DataConfig& data_config() const override { return config_; }
  bool prepare(const runtime::InferenceRequest&, const data::LiveRecording&, std::string*) override { return true; }
  bool act(const runtime::InferenceRequest& request, runtime::Chunk* out, std::string*) override {
    const io::msg::LoaderCommand c = command_();
    out->obs_stamp_ns = request.obs_stamp_ns;
    out->arrival_ns = -1;
    out->steps = steps_;
    for (int k = 0; k < steps_; ++k) out->actions[k] = {c.vx, c.articulation, c.vx * step_s_, 0.0, c.boom_rate, c.bucket_rate};
    return true;
  }

 private:
  std::function<io::msg::LoaderCommand()> command_;
  int steps_;
  double step_s_;
  DataConfig config_;
};

class ZeroSource final : public ChunkSource {
 public:
  explicit ZeroSource(int steps) : steps_(steps) {}
  std::string name() const override { return "zero"; }
  bool uses_lidar() const override { return true; }
  const DataConfig& data_config() const override { return config_; }
  bool prepare(const runtime::InferenceRequest&, const data::LiveRecording&, std::string*) override { return true; }
  bool act(const runtime::InferenceRequest& request, runtime::Chunk* out, std::string*) override {
    out->obs_stamp_ns = request.obs_stamp_ns;
    out->arrival_ns = -1;
    out->steps = steps_;
    for (int k = 0; k < steps_; ++k) out->actions[k] = {};
    return true;
  }

 private:
  int steps_;
  DataConfig config_;
};

}  // namespace

std::unique_ptr<ChunkSource> make_expert_source(std::function<io::msg::LoaderCommand()> command, int steps,
                                                double step_s) {
  return std::make_unique<ExpertSource>(std::move(command), steps, step_s);
}

std::unique_ptr<ChunkSource> make_zero_source(int steps) { return std::make_unique<ZeroSource>(steps); }

SourceKind source_kind(const std::string& policy) {
  if (policy == "expert") return SourceKind::Expert;
  if (policy == "zero") return SourceKind::Zero;
  return SourceKind::Model;
}

}  // namespace sensvla::loop
