// A live recording's observation at a tick (see live_observation.h).
#include "policy/live_observation.h"

#include "core/error.h"
#include "data/sync.h"

namespace sensvla::policy {

LiveObservationBuilder::LiveObservationBuilder(DataConfig config, ViewSize view_size, bool with_lidar)
    : config_(config), view_size_(view_size), with_lidar_(with_lidar) {}

LiveObservationBuilder::~LiveObservationBuilder() = default;

std::string LiveObservationBuilder::refusal(const data::Recording& r, int64_t t0) const {
  std::string detail;
  if (data::decide_live(r, config_, t0, &detail) != data::Discard::Kept) return detail;
  // The cloud is expressed in lidar_front at t0, so its frame must be known.
  if (with_lidar_ && r.lidar_frame[0].empty())
    return std::string("lidar: no message yet on ") + data::Topics::lidar[0] + " (its frame places the cloud)";
  return "";
}

bool LiveObservationBuilder::build(const data::LiveRecording& live, int64_t t0, Observation* out, std::string* why_not) {
  const data::Recording& r = live.recording();
  std::string why = refusal(r, t0);
  if (why.empty()) {
    // The assembler holds the recording it was made for, so an address
    // match means the same recording, never a new one at a reused address.
    if (!assembler_ || &assembler_->recording() != &r)
      assembler_ = std::make_unique<data::SampleAssembler>(live.shared_recording(), config_, live.message_source());
    try {
      assembler_->assemble(t0, &sample_, with_lidar_, &times_, /*with_actions=*/false);
      prepare_views(sample_, view_size_);
      *out = observation_from_sample(sample_);
    } catch (const Error& e) {
      why = std::string("assembly: ") + e.what();
    }
  }
  if (why_not) *why_not = r.path + ": t0 " + std::to_string(t0) + ": " + why;
  if (why.empty() && why_not) why_not->clear();
  return why.empty();
}

}  // namespace sensvla::policy
