// A Recording grown one message at a time: the decoding, validation and
// problem lines of load_recording (which is built on it), for any source of
// CDR messages — the file's reader or the runtime's live subscriptions.
//
//   message (topic, log time, sequence, CDR bytes) --add--> Recording series
//                                                  \--> problems (dropped)
//
// Each stream stays sorted by stamp: an arrival with a lower stamp than the
// stream's previous arrival is a `backwards` step, exactly as the file's
// recorder order would show it, and is filed at its stamp's place (after the
// entries with an equal stamp, so ties keep arrival order; the same order a
// stable sort of the whole file gives). Calibration (frames resolved to
// base_link, calibration_problem) is kept current after every add. A
// message that does not decode never throws: it is a problem line naming the
// message ("offset N" from a file, "log time N" otherwise) and is left out.
// Torch-free; not thread-safe (one writer).
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <utility>

#include "data/recording.h"

namespace sensvla::io {
struct MessageView;
namespace msg {
struct PointCloud2;
}
}  // namespace sensvla::io

namespace sensvla::data {

class RecordingBuilder {
 public:
  // Fills `*recording`, which must outlive the builder; its path and name
  // start the problem lines.
  explicit RecordingBuilder(Recording* recording);
  ~RecordingBuilder();
  RecordingBuilder(RecordingBuilder&&) noexcept;
  RecordingBuilder& operator=(RecordingBuilder&&) noexcept;

  // What one add() did with the message.
  struct Added {
    bool kept = false;   // filed into a series or into the calibration
    bool heavy = false;  // kept as a MessageRef (camera frame, lidar sweep): its bytes are read again at assembly
    MessageRef ref;      // the reference filed when heavy
  };

  // A message without a file offset (live): problem lines say "log time N".
  Added add(const std::string& topic, uint64_t log_time, uint32_t sequence, const uint8_t* data, size_t size);
  // A message read from a file: problem lines name its end offset.
  Added add(const io::MessageView& message);

 private:
  struct Incoming;  // one message and where it came from (recording_builder.cpp)
  Added add_at(const Incoming& m);
  void dispatch(const Incoming& m, Added* added);
  void on_camera(int camera, const Incoming& m, Added* added);
  void on_lidar(int lidar, const Incoming& m, Added* added);
  void on_imu(int imu, const Incoming& m);
  bool on_vehicle(const Incoming& m);  // odom, joints, command
  template <class T>
  void file(Series<T>& s, const std::string& topic, int64_t stamp, T value);
  void resolve_calibration();

  Recording* r_;
  // The previous arrival's stamp per stream (keyed by the series): what a
  // backwards step is measured against, whatever place the arrival took.
  std::map<const void*, int64_t> last_arrival_;
  std::map<std::string, std::pair<std::string, Pose>> tf_;  // child -> (parent, transform)
  std::array<std::set<std::string>, Topics::kImus> imu_frames_;
  bool calibration_changed_ = true;
  std::unique_ptr<io::msg::PointCloud2> cloud_;  // reused: validating a sweep allocates once
};

}  // namespace sensvla::data
