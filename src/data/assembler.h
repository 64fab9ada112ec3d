// Sample assembly from the recording file: the camera frames (JPEG decoded
// with libjpeg-turbo, or raw rgb8 Image) and the lidar cloud accumulated over
// the window from both lidars, each point moved into lidar_front at t0:
//
//   p_lf(t0) = inv(T_odom_base(t0) * T_base_lf) * T_odom_base(t_p) * T_base_sensor * p
//
// with T_odom_base interpolated at every point's own time t_p = sweep stamp
// + t (the sweep stamp is the sweep START, t >= 0 the offset). Points later
// than t0 (the tail of a sweep that started just before t0) are not yet
// observable at t0 and are left out; non-finite points are skipped.
// The heavy messages come from a MessageSource: the recording's file (one
// covering read per sample) or a live recording's in-memory store
// (live_recording.h); either way the same lines below decode and
// accumulate them, so a live observation is built exactly like a training
// sample.
// One assembler per worker thread: it keeps its own reader and buffers;
// readers of several workers may share one chunk cache (io/chunk_cache.h),
// so a chunk decompressed for one sample serves its neighbours too.
// Torch-free.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "data/recording.h"
#include "data/sample.h"

namespace sensvla::io {
class ChunkCache;
class McapReader;
struct ReadOptions;
namespace msg {
struct PointCloud2;
}
}  // namespace sensvla::io

namespace sensvla::data {

// Seconds spent per stage, accumulated over calls.
struct StageTimes {
  double read_s = 0;    // MCAP read + CDR decode of the heavy messages
  double decode_s = 0;  // JPEG decode / raw copy
  double lidar_s = 0;   // accumulation with ego-motion compensation
  double lowdim_s = 0;  // state, history, actions
  double transform_s = 0;  // transform pipeline (loader only)
  double collate_s = 0;    // copying a batch into tensors (loader only)
  int64_t samples = 0;
};

// Appends the points of `cloud` (a sweep of the lidar whose extrinsics are
// `sensor_in_base`) to `out` as (x, y, z, intensity, lag) rows in lidar_front
// at t0. `odom_to_lf` = inv(T_odom_base(t0) * T_base_lf).
void compensate_sweep(const Recording& r, const io::msg::PointCloud2& cloud, const Pose& sensor_in_base,
                      const Pose& odom_to_lf, int64_t t0, std::vector<float>* out);

// One heavy message a sample needs (a camera frame, a lidar sweep, a BEV
// map), by its reference in the recording, and the slot it fills (-1: not
// that kind).
struct WantedMessage {
  std::string topic;
  MessageRef ref;
  int camera = -1, lidar = -1;
};

// The one read that covers `wanted`: from its earliest to its latest log
// time, its topics only, without prefetch (one small range per sample: a
// second thread would only add latency).
io::ReadOptions covering_read(const std::vector<WantedMessage>& wanted);

// Where the bytes of a sample's heavy messages are found again.
class MessageSource {
 public:
  // wanted[index] found: its CDR bytes (valid during the call) and `where`,
  // the message's name for error lines.
  using Found = std::function<void(size_t index, const uint8_t* data, size_t size, const std::string& where)>;
  virtual ~MessageSource() = default;
  // Calls `found` once for each of `wanted` it holds, in log-time order
  // (ties in recorded order: the order the lidar points are accumulated
  // in); returns how many it found.
  virtual size_t fetch(const std::vector<WantedMessage>& wanted, const Found& found) = 0;
};

// The recording file at `path` (opened at the first fetch), one
// covering_read per fetch; `chunk_cache` may be null.
std::unique_ptr<MessageSource> file_message_source(std::string path, std::shared_ptr<io::ChunkCache> chunk_cache);

class SampleAssembler {
 public:
  // Reads the recording's file; `chunk_cache` may be null (every sample
  // decompresses its chunks).
  SampleAssembler(std::shared_ptr<const Recording> recording, DataConfig config,
                  std::shared_ptr<io::ChunkCache> chunk_cache = nullptr);
  // Reads the heavy messages from `source` (a live recording's store).
  SampleAssembler(std::shared_ptr<const Recording> recording, DataConfig config, std::unique_ptr<MessageSource> source);
  ~SampleAssembler();

  // Builds the full sample at a kept tick. `with_lidar` false leaves the
  // points empty (the baseline model loads no lidar); `with_actions` false
  // leaves the action chunk empty (live: there is no future yet).
  void assemble(int64_t t0, Sample* out, bool with_lidar = true, StageTimes* times = nullptr, bool with_actions = true);

  const Recording& recording() const { return *recording_; }

 private:
  void read_heavy(const std::vector<WantedMessage>& wanted, Sample* out, bool with_lidar, StageTimes* times);

  std::shared_ptr<const Recording> recording_;
  DataConfig config_;
  std::unique_ptr<MessageSource> source_;
  std::unique_ptr<io::msg::PointCloud2> cloud_;  // reused decode buffer
};

}  // namespace sensvla::data
