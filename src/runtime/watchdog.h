// Stream health and the runtime's modes (SPEC §10).
//
//   messages ──► MessageSummary ──► Watchdog::on_message   (per stream: newest
//   (caller or the helpers below)                           stamp, validity)
//   every tick ──► Watchdog::update(now, last chunk, cmd)  ──► Mode + reason
//
// A stream is *stale* when its newest header stamp is older than its limit
// (streams.h), or when it has sent nothing yet; *invalid* when its newest
// message is: black (camera: >= 99.9 % of pixels <= 4 in every channel),
// frozen (the same content hash for 3 messages in a row), sparse (lidar:
// fewer than 10 % of its usual finite points, or none), or non-finite (a
// NaN/inf in a numeric field). "Usual" is a running level: initialised
// from the configured nominal count or else the first non-empty sweep, then
// an exponential moving average (alpha 0.05, about 2 s at 10 Hz) of the
// sweeps judged healthy, so a sparse or frozen spell never drags it down.
//
// Freeze detection needs content that cannot repeat in healthy data: camera
// frames, lidar sweeps and IMU samples carry sensor noise. Odometry and
// joints legitimately repeat while the machine stands still, so their
// summaries carry a hash only while it moves (numeric_summary's
// `repeats_expected`); a summary without a hash (0) resets the count.
//
// Every cause (a stream unhealthy, or no new chunk for 600 ms once chunks
// have come) is *held* from the tick it is seen until it has been clear for
// 25 ticks. The mode is a function of the held causes, so a mode is entered
// on the first tick that sees its cause (within the SPEC's 2 ticks) and left
// exactly 25 clear ticks later:
//
//   IMU/odometry/joints, inference overrun, or cameras and lidar both ─► stopping
//   a camera (lidar fine) ─► no_camera (stopping for a model without lidar,
//                            unless the operator chose to continue)
//   a lidar (cameras fine) ─► no_lidar           nothing held ─► nominal
//   stopping ─► stopped once |vx| < 0.05 m/s: measured (odometry) while
//   odometry is healthy, else the commanded vx, below that for 25 ticks.
//
// The runtime starts in `stopped` (no stream has spoken yet) and leaves it
// like any other stop. Units: ns, m/s. Threading: one thread (the control
// thread) calls everything; nothing allocates after construction.
// Torch-free.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>

#include "runtime/streams.h"

namespace sensvla::runtime {

enum class Mode : uint8_t { Nominal, NoCamera, NoLidar, Stopping, Stopped };
inline constexpr int kModeCount = 5;
// "nominal", "no_camera", "no_lidar", "stopping", "stopped" (SPEC §10).
const char* mode_name(Mode mode);
// /runtime/status level: 0 nominal, 1 no_camera/no_lidar, 2 stopping/stopped.
int mode_level(Mode mode);

// What one message says about its stream. Fill it by hand or with the
// helpers below; fields a stream does not have keep their defaults.
struct MessageSummary {
  StreamId stream = StreamId::CameraFront;
  int64_t stamp_ns = 0;       // header stamp (acquisition time), ns
  bool finite = true;         // every numeric field finite
  bool black = false;         // camera: a black frame
  uint64_t content_hash = 0;  // content without the stamp; 0 = no freeze check
  int64_t points = -1;        // lidar: finite points in the sweep; < 0 = not counted (no sparse check)
  double vx = std::numeric_limits<double>::quiet_NaN();            // odometry: twist.linear.x, m/s
  double articulation = std::numeric_limits<double>::quiet_NaN();  // joints: articulation angle, rad
};

// Cheap content hash of a buffer: every byte up to 32 KiB, above that 4096
// evenly spaced 8-byte words plus the last word and the size. Healthy frames
// and sweeps differ almost everywhere (sensor noise); a frozen one is the
// same buffer, so a sample suffices. Never 0.
uint64_t content_hash(const uint8_t* data, size_t size) noexcept;

// Camera frame, [height, width, 3] RGB with `row_bytes` per row: black
// (SPEC: >= 99.9 % of pixels <= 4 in every channel; the scan stops as soon
// as more than 0.1 % are brighter) and the content hash of the pixels.
MessageSummary camera_summary(StreamId stream, int64_t stamp_ns, const uint8_t* rgb, int64_t height, int64_t width,
                              int64_t row_bytes) noexcept;

// Lidar sweep of `n` points, `point_step` bytes each, float32 x, y, z at
// `xyz_offset`: the finite points (non-finite points are no-returns, which
// sample assembly skips, not a numeric fault) and the hash of the bytes.
MessageSummary lidar_summary(StreamId stream, int64_t stamp_ns, const uint8_t* data, size_t n, size_t point_step,
                             size_t xyz_offset) noexcept;

// IMU, odometry or joints: the numeric fields (stamp excluded) as doubles.
// finite = all finite; the hash is set unless `repeats_expected` (odometry
// and joints of a machine at rest). The caller sets `vx` for odometry and
// `articulation` for joints.
MessageSummary numeric_summary(StreamId stream, int64_t stamp_ns, const double* values, size_t n,
                               bool repeats_expected) noexcept;

struct WatchdogConfig {
  std::array<int64_t, kStreamCount> stale_ns = default_stale_ns();
  int frozen_messages = 3;          // the same content this many times in a row
  double sparse_fraction = 0.10;    // of the usual point count
  double usual_alpha = 0.05;        // EMA weight of a healthy sweep (~2 s at 10 Hz)
  std::array<double, 2> nominal_points = {0, 0};  // front, rear lidar; 0 = learn from the first sweep
  int clear_ticks = 25;             // a cause held this long after it was last seen
  int64_t overrun_ns = 600'000'000; // no new chunk this long: stopping
  double stopped_speed = 0.05;      // m/s
  bool model_uses_lidar = true;     // false: the baseline (no BEV pathway)
  bool continue_without_camera = false;  // operator's choice for a model without lidar

  static constexpr std::array<int64_t, kStreamCount> default_stale_ns() {
    // camera 200 ms, lidar 300 ms, IMU 50 ms, odometry and joints 100 ms.
    return {200'000'000, 200'000'000, 300'000'000, 300'000'000, 50'000'000,
            50'000'000,  50'000'000,  100'000'000, 100'000'000};
  }
};

// What is wrong with a stream, or with inference.
enum class Problem : uint8_t { None, NoMessage, Stale, NonFinite, Black, Frozen, Sparse, Overrun };
const char* problem_name(Problem p);  // "none", "no_message", "stale", ...

// The model input a mode implies (SPEC §10 table): cameras masked as in the
// `no-cam` ablation, BEV masked as in `no-bev`.
struct ModelInput {
  bool mask_cameras = false;
  bool mask_bev = false;
};

class Watchdog {
 public:
  explicit Watchdog(WatchdogConfig config = {});

  void on_message(const MessageSummary& m) noexcept;
  // One tick: stream health, held causes, the mode. `last_chunk_arrival_ns`
  // is the clock time the newest chunk arrived (< 0: none yet, no overrun
  // possible); `vx_commanded` the last command. Returns the mode.
  Mode update(int64_t now_ns, int64_t last_chunk_arrival_ns, double vx_commanded) noexcept;

  Mode mode() const { return mode_; }
  bool changed() const { return changed_; }  // on the last update
  const char* reason() const { return reason_; }  // "" in nominal
  ModelInput model_input() const;
  Problem problem(StreamId s) const { return streams_[stream_index(s)].now; }  // as of the last update
  bool held(StreamId s) const;
  double usual_points(StreamId lidar) const { return streams_[stream_index(lidar)].usual_points; }
  const WatchdogConfig& config() const { return config_; }

 private:
  struct Cause {
    Problem now = Problem::NoMessage;   // this tick
    Problem last = Problem::NoMessage;  // the last problem seen (for the reason)
    int clear = 0;                      // ticks clear since `last`
    int64_t detail = 0, limit = 0;      // numbers of `last` for the reason (ms, points, repeats)
    void tick(Problem p, int64_t d, int64_t l);
  };
  struct StreamState : Cause {
    int64_t newest_stamp = std::numeric_limits<int64_t>::min();
    bool has_message = false;
    Problem invalid = Problem::None;  // of the newest message
    int64_t invalid_detail = 0, invalid_limit = 0;
    uint64_t last_hash = 0;
    int run = 0;
    double usual_points = 0;
    double vx = std::numeric_limits<double>::quiet_NaN();
  };
  bool held(const Cause& c) const { return c.now != Problem::None || c.clear < config_.clear_ticks; }
  void judge_lidar(StreamState& s, const MessageSummary& m);
  Mode target_mode(bool* stop_for_camera) const;
  bool standing_still(double vx_commanded) const;
  void write_reason(bool stop_for_camera);

  WatchdogConfig config_;
  std::array<StreamState, kStreamCount> streams_;
  Cause overrun_;
  Mode mode_ = Mode::Stopped;
  bool changed_ = false;
  int command_still_ticks_ = 0;
  char reason_[320] = "";
};

}  // namespace sensvla::runtime
