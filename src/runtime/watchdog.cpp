// Stream health, held causes and the mode machine of watchdog.h, and the
// helpers that turn a message's payload into its summary.
#include "runtime/watchdog.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "core/splitmix.h"

namespace sensvla::runtime {
namespace {

constexpr int64_t kMs = 1'000'000;

uint64_t load_word(const uint8_t* p) {
  uint64_t w;
  std::memcpy(&w, p, sizeof(w));
  return w;
}


// Appends printf-formatted text to a fixed buffer, truncating (no allocation).
class Text {
 public:
  Text(char* buffer, size_t size) : buf_(buffer), size_(size) { buf_[0] = '\0'; }
  template <class... Args>
  void add(const char* format, Args... args) {
    if (used_ + 1 >= size_) return;
    const int n = std::snprintf(buf_ + used_, size_ - used_, format, args...);
    if (n > 0) used_ = std::min(size_ - 1, used_ + static_cast<size_t>(n));
  }
  void separate() {
    if (used_ > 0) add("; ");
  }

 private:
  char* buf_;
  size_t size_;
  size_t used_ = 0;
};

}  // namespace

const char* mode_name(Mode mode) {
  switch (mode) {
    case Mode::Nominal: return "nominal";
    case Mode::NoCamera: return "no_camera";
    case Mode::NoLidar: return "no_lidar";
    case Mode::Stopping: return "stopping";
    case Mode::Stopped: return "stopped";
  }
  return "?";
}

int mode_level(Mode mode) {
  switch (mode) {
    case Mode::Nominal: return 0;
    case Mode::NoCamera:
    case Mode::NoLidar: return 1;
    default: return 2;
  }
}

const char* problem_name(Problem p) {
  switch (p) {
    case Problem::None: return "none";
    case Problem::NoMessage: return "no_message";
    case Problem::Stale: return "stale";
    case Problem::NonFinite: return "non_finite";
    case Problem::Black: return "black";
    case Problem::Frozen: return "frozen";
    case Problem::Sparse: return "sparse";
    case Problem::Overrun: return "overrun";
  }
  return "?";
}

uint64_t content_hash(const uint8_t* data, size_t size) noexcept {
  constexpr size_t kWords = 4096;
  uint64_t h = splitmix64(0x5EB5A11ull ^ size);
  if (size <= kWords * 8) {
    size_t i = 0;
    for (; i + 8 <= size; i += 8) h = splitmix64(h ^ load_word(data + i));
    uint64_t tail = 0;
    if (size > i) std::memcpy(&tail, data + i, size - i);
    h = splitmix64(h ^ tail);
  } else {
    // Word k starts at k * (size - 8) / (kWords - 1): the first at 0, the last at size - 8.
    const size_t span = size - 8;
    for (size_t k = 0; k < kWords; ++k) h = splitmix64(h ^ load_word(data + k * span / (kWords - 1)));
  }
  return h == 0 ? 1 : h;
}

MessageSummary camera_summary(StreamId stream, int64_t stamp_ns, const uint8_t* rgb, int64_t height, int64_t width,
                              int64_t row_bytes) noexcept {
  MessageSummary m;
  m.stream = stream;
  m.stamp_ns = stamp_ns;
  const int64_t pixels = height * width;
  // Black: bright pixels (any channel > 4) at most 0.1 % of all.
  int64_t bright = 0;
  bool black = pixels > 0;
  for (int64_t y = 0; y < height && black; ++y) {
    const uint8_t* row = rgb + y * row_bytes;
    for (int64_t x = 0; x < width; ++x) {
      const uint8_t* p = row + 3 * x;
      if (p[0] > 4 || p[1] > 4 || p[2] > 4) {
        if (++bright * 1000 > pixels) {
          black = false;
          break;
        }
      }
    }
  }
  m.black = black;
  m.content_hash = content_hash(rgb, static_cast<size_t>(height * row_bytes));
  return m;
}

MessageSummary lidar_summary(StreamId stream, int64_t stamp_ns, const uint8_t* data, size_t n, size_t point_step,
                             size_t xyz_offset) noexcept {
  MessageSummary m;
  m.stream = stream;
  m.stamp_ns = stamp_ns;
  int64_t finite = 0;
  for (size_t i = 0; i < n; ++i) {
    float xyz[3];
    std::memcpy(xyz, data + i * point_step + xyz_offset, sizeof(xyz));
    finite += std::isfinite(xyz[0]) && std::isfinite(xyz[1]) && std::isfinite(xyz[2]);
  }
  m.points = finite;
  m.content_hash = content_hash(data, n * point_step);
  return m;
}

MessageSummary numeric_summary(StreamId stream, int64_t stamp_ns, const double* values, size_t n,
                               bool repeats_expected) noexcept {
  MessageSummary m;
  m.stream = stream;
  m.stamp_ns = stamp_ns;
  for (size_t i = 0; i < n; ++i) m.finite = m.finite && std::isfinite(values[i]);
  if (!repeats_expected) m.content_hash = content_hash(reinterpret_cast<const uint8_t*>(values), n * sizeof(double));
  return m;
}

void Watchdog::Cause::tick(Problem p, int64_t d, int64_t l) {
  now = p;
  if (p != Problem::None) {
    last = p;
    detail = d;
    limit = l;
    clear = 0;
  } else if (clear < (1 << 30)) {
    ++clear;
  }
}

Watchdog::Watchdog(WatchdogConfig config) : config_(config) {
  overrun_.now = overrun_.last = Problem::None;
  overrun_.clear = config_.clear_ticks;
  for (int lidar = 0; lidar < 2; ++lidar) {
    streams_[stream_index(StreamId::LidarFront) + lidar].usual_points = config_.nominal_points[lidar];
  }
  write_reason(false);
}

bool Watchdog::held(StreamId s) const { return held(streams_[stream_index(s)]); }

void Watchdog::judge_lidar(StreamState& s, const MessageSummary& m) {
  const auto points = static_cast<double>(m.points);
  if (s.usual_points <= 0 && points > 0) s.usual_points = points;  // the first non-empty sweep
  const bool sparse = points <= 0 || points < config_.sparse_fraction * s.usual_points;
  if (sparse && s.invalid == Problem::None) {
    s.invalid = Problem::Sparse;
    s.invalid_detail = static_cast<int64_t>(points);
    s.invalid_limit = static_cast<int64_t>(std::llround(s.usual_points));
  }
  if (s.invalid == Problem::None) s.usual_points += config_.usual_alpha * (points - s.usual_points);
}

void Watchdog::on_message(const MessageSummary& m) noexcept {
  StreamState& s = streams_[stream_index(m.stream)];
  if (!s.has_message || m.stamp_ns > s.newest_stamp) s.newest_stamp = m.stamp_ns;
  s.has_message = true;
  // Freeze: the run of identical content hashes.
  if (m.content_hash == 0) {
    s.run = 0;
  } else if (m.content_hash == s.last_hash) {
    ++s.run;
  } else {
    s.run = 1;
  }
  s.last_hash = m.content_hash;
  // The newest message's validity, in order of precedence.
  s.invalid = Problem::None;
  s.invalid_detail = s.invalid_limit = 0;
  if (!m.finite) {
    s.invalid = Problem::NonFinite;
  } else if (m.black) {
    s.invalid = Problem::Black;
  } else if (s.run >= config_.frozen_messages) {
    s.invalid = Problem::Frozen;
    s.invalid_detail = s.run;
  }
  if (stream_kind(m.stream) == StreamKind::Lidar && m.points >= 0) judge_lidar(s, m);
  if (m.stream == StreamId::Odom) s.vx = m.vx;
}

Mode Watchdog::update(int64_t now_ns, int64_t last_chunk_arrival_ns, double vx_commanded) noexcept {
  for (StreamId id : kAllStreams) {
    StreamState& s = streams_[stream_index(id)];
    const int64_t limit = config_.stale_ns[stream_index(id)];
    if (!s.has_message) {
      s.tick(Problem::NoMessage, 0, limit / kMs);
    } else if (now_ns - s.newest_stamp > limit) {
      s.tick(Problem::Stale, (now_ns - s.newest_stamp) / kMs, limit / kMs);
    } else {
      s.tick(s.invalid, s.invalid_detail, s.invalid_limit);
    }
  }
  const int64_t chunk_age = last_chunk_arrival_ns < 0 ? 0 : now_ns - last_chunk_arrival_ns;
  if (last_chunk_arrival_ns >= 0 && chunk_age > config_.overrun_ns) {
    overrun_.tick(Problem::Overrun, chunk_age / kMs, config_.overrun_ns / kMs);
  } else {
    overrun_.tick(Problem::None, 0, 0);
  }
  command_still_ticks_ = std::abs(vx_commanded) < config_.stopped_speed ? command_still_ticks_ + 1 : 0;

  bool stop_for_camera = false;
  const Mode target = target_mode(&stop_for_camera);
  Mode next = target;
  if (target == Mode::Stopping) {
    if (mode_ == Mode::Stopped || (mode_ == Mode::Stopping && standing_still(vx_commanded))) {
      next = Mode::Stopped;
    }
  }
  changed_ = next != mode_;
  mode_ = next;
  write_reason(stop_for_camera);
  return mode_;
}

Mode Watchdog::target_mode(bool* stop_for_camera) const {
  bool camera = false, lidar = false, state = held(overrun_);
  for (StreamId id : kAllStreams) {
    if (!held(streams_[stream_index(id)])) continue;
    switch (stream_kind(id)) {
      case StreamKind::Camera: camera = true; break;
      case StreamKind::Lidar: lidar = true; break;
      default: state = true;
    }
  }
  if (state || (camera && lidar)) return Mode::Stopping;
  if (camera) {
    if (config_.model_uses_lidar || config_.continue_without_camera) return Mode::NoCamera;
    *stop_for_camera = true;
    return Mode::Stopping;
  }
  return lidar ? Mode::NoLidar : Mode::Nominal;
}

bool Watchdog::standing_still(double vx_commanded) const {
  const StreamState& odom = streams_[stream_index(StreamId::Odom)];
  if (odom.now == Problem::None && std::isfinite(odom.vx)) return std::abs(odom.vx) < config_.stopped_speed;
  // Odometry is the failed stream: trust the command once it has been
  // still for as long as a cause is held (1 s, ~3 drivetrain lags).
  return std::abs(vx_commanded) < config_.stopped_speed && command_still_ticks_ >= config_.clear_ticks;
}

ModelInput Watchdog::model_input() const {
  ModelInput in;
  for (StreamId id : kAllStreams) {
    if (!held(streams_[stream_index(id)])) continue;
    if (stream_kind(id) == StreamKind::Camera) in.mask_cameras = true;
    if (stream_kind(id) == StreamKind::Lidar && config_.model_uses_lidar) in.mask_bev = true;
  }
  return in;
}

void Watchdog::write_reason(bool stop_for_camera) {
  Text text(reason_, sizeof(reason_));
  auto describe = [&](const char* name, const Cause& c, StreamKind kind) {
    if (!held(c)) return;
    text.separate();
    text.add("%s: ", name);
    const auto detail = static_cast<long long>(c.detail), limit = static_cast<long long>(c.limit);
    const char* what = kind == StreamKind::Camera ? "image" : kind == StreamKind::Lidar ? "sweep" : "message";
    switch (c.last) {
      case Problem::NoMessage: text.add("no message yet"); break;
      case Problem::Stale: text.add("stale, newest message %lld ms old (limit %lld ms)", detail, limit); break;
      case Problem::NonFinite: text.add("NaN or infinite values"); break;
      case Problem::Black: text.add("black frame"); break;
      case Problem::Frozen: text.add("frozen, the same %s %lld times in a row", what, detail); break;
      case Problem::Sparse:
        text.add("sparse, %lld points < %.0f %% of the usual %lld", detail, config_.sparse_fraction * 100, limit);
        break;
      case Problem::Overrun: text.add("no new chunk for %lld ms (limit %lld ms)", detail, limit); break;
      case Problem::None: break;
    }
    if (c.now == Problem::None) text.add(" (clear for %d of %d ticks)", c.clear, config_.clear_ticks);
  };
  // The causes of a stop first, then the degradations.
  for (StreamId id : {StreamId::ImuFront, StreamId::ImuRear, StreamId::ImuCab, StreamId::Odom, StreamId::Joints}) {
    describe(stream_name(id), streams_[stream_index(id)], stream_kind(id));
  }
  describe("inference", overrun_, StreamKind::Joints);
  for (StreamId id : {StreamId::CameraFront, StreamId::CameraRear, StreamId::LidarFront, StreamId::LidarRear}) {
    describe(stream_name(id), streams_[stream_index(id)], stream_kind(id));
  }
  if (stop_for_camera) text.add(" (the model has no lidar: stopping)");
}

}  // namespace sensvla::runtime
