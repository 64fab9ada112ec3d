// What fills the runtime's action chunks in the closed loop: a trained
// checkpoint (policy::Policy over observations built by the dataset's own
// code), the scripted expert, or nothing.
//
//   expert  the scripted operator's command at the observation time, held
//           for the chunk (dx = vx·S, dy = 0): the operator drives through
//           the same runtime path (latency, executor, watchdog, limits) as a
//           model, which checks the harness itself
//   zero    every action 0: the machine is commanded to stand still
//   model   sensvla or the baseline from a checkpoint directory
//
// A chunk is made in two steps, so that a live node can guard its
// recording (data::LiveRecording is not thread-safe) only while the
// observation is assembled and never while the model runs:
//   prepare(request, live)  reads `live`: assembles the observation (a few ms)
//   act(request, out)       computes the chunk from it; does not touch `live`
// compute() is the two in a row (the harness's inference step). All of them
// run on whatever thread calls them (the harness, or the DDS node's
// inference thread); one caller at a time.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "core/config.h"
#include "io/ros_messages.h"
#include "runtime/controller.h"

namespace sensvla::data {
class LiveRecording;
}

namespace sensvla::loop {

class ChunkSource {
 public:
  virtual ~ChunkSource() = default;
  virtual std::string name() const = 0;
  // Whether the model reads lidar (the watchdog's model_uses_lidar).
  virtual bool uses_lidar() const = 0;
  // The sample rules the observations follow (the checkpoint's data config;
  // the defaults for expert and zero).
  virtual const DataConfig& data_config() const = 0;
  // The observation for `request` (its obs_stamp_ns is the observation
  // time) from the messages the runtime received (`live`). false with a
  // one-line reason when none can be made yet (e.g. not enough history).
  virtual bool prepare(const runtime::InferenceRequest& request, const data::LiveRecording& live,
                       std::string* why) = 0;
  // The chunk for the request the last successful prepare() was given
  // (masks and rtc's prefix as the runtime asks). false with a reason.
  virtual bool act(const runtime::InferenceRequest& request, runtime::Chunk* out, std::string* why) = 0;
  // prepare() then act().
  bool compute(const runtime::InferenceRequest& request, const data::LiveRecording& live, runtime::Chunk* out,
               std::string* why) {
    return prepare(request, live, why) && act(request, out, why);
  }
};

// The scripted operator; `command` returns its command at the current tick.
std::unique_ptr<ChunkSource> make_expert_source(std::function<io::msg::LoaderCommand()> command, int steps = 10,
                                                double step_s = 0.2);
std::unique_ptr<ChunkSource> make_zero_source(int steps = 10);
// A checkpoint directory. BadInput for an unusable directory (policy::Policy::load).
std::unique_ptr<ChunkSource> make_model_source(const std::string& checkpoint_dir, const std::string& device);

// "expert", "zero" or a checkpoint directory: which kind `policy` names.
enum class SourceKind { Expert, Zero, Model };
SourceKind source_kind(const std::string& policy);

}  // namespace sensvla::loop
