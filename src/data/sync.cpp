// The sync rules of SPEC §3 in their documented order (see sync.h).
#include "data/sync.h"

#include <algorithm>
#include <cstdlib>

namespace sensvla::data {

const char* discard_name(Discard reason) {
  switch (reason) {
    case Discard::Kept: return "kept";
    case Discard::Calibration: return "calibration";
    case Discard::SequenceEdge: return "sequence_edge";
    case Discard::TimeBackwards: return "time_backwards";
    case Discard::CommandMissing: return "command_missing";
    case Discard::Camera: return "camera";
    case Discard::Lidar: return "lidar";
    case Discard::SensorGap: return "sensor_gap";
  }
  return "?";
}

const std::array<Discard, kDiscardReasons>& discard_order() {
  static const std::array<Discard, kDiscardReasons> order = {Discard::Calibration,    Discard::SequenceEdge,
                                                             Discard::TimeBackwards,  Discard::CommandMissing,
                                                             Discard::Camera,         Discard::Lidar,
                                                             Discard::SensorGap};
  return order;
}

int64_t last_at_or_before(const std::vector<int64_t>& stamps, int64_t t) {
  return static_cast<int64_t>(std::upper_bound(stamps.begin(), stamps.end(), t) - stamps.begin()) - 1;
}

int64_t nearest(const std::vector<int64_t>& stamps, int64_t t) {
  if (stamps.empty()) return -1;
  const auto it = std::lower_bound(stamps.begin(), stamps.end(), t);
  if (it == stamps.end()) return static_cast<int64_t>(stamps.size()) - 1;
  const int64_t i = it - stamps.begin();
  if (i > 0 && t - stamps[i - 1] <= stamps[i] - t) return i - 1;
  return i;
}

namespace {

bool within(const std::vector<int64_t>& stamps, int64_t t, int64_t tolerance) {
  const int64_t i = nearest(stamps, t);
  return i >= 0 && std::llabs(stamps[i] - t) <= tolerance;
}

// The ticks a sample at t0 needs: state ticks (t0 and the history) and
// chunk steps 0..A (A for the end pose of the last displacement).
struct Needs {
  std::vector<int64_t> history, chunk;  // history oldest first; chunk[0] = t0
};

Needs needs_of(int64_t t0, const DataConfig& c) {
  const int64_t dt = tick_ns(c);
  Needs n;
  for (int k = c.history_length; k >= 1; --k) n.history.push_back(t0 - int64_t{k} * c.history_stride * dt);
  for (int k = 0; k <= c.chunk_length; ++k) n.chunk.push_back(t0 + int64_t{k} * c.chunk_stride * dt);
  return n;
}

class Rules {
 public:
  Rules(const Recording& r, const DataConfig& c) : r_(r), c_(c), dt_(tick_ns(c)) {}

  Discard decide(int64_t t0) const {
    const Needs n = needs_of(t0, c_);
    if (!r_.calibration_problem.empty()) return Discard::Calibration;
    if (!inside_commands(n)) return Discard::SequenceEdge;
    if (backwards_near(n)) return Discard::TimeBackwards;
    if (!commands_present(n)) return Discard::CommandMissing;
    if (!cameras_fresh(t0)) return Discard::Camera;
    if (!lidars_full(t0)) return Discard::Lidar;
    if (!sensors_near(t0, n)) return Discard::SensorGap;
    return Discard::Kept;
  }

 private:
  int64_t half_tick() const { return dt_ / 2; }

  bool inside_commands(const Needs& n) const {
    const auto& s = r_.command.stamps;
    const int64_t first = n.history.empty() ? n.chunk.front() : n.history.front();
    return first >= s.front() - half_tick() && n.chunk.back() <= s.back() + half_tick();
  }
  bool backwards_near(const Needs& n) const {
    const int64_t tol = seconds_ns(c_.sensor_tolerance_s);
    const int64_t lo = (n.history.empty() ? n.chunk.front() : n.history.front()) - seconds_ns(c_.lidar_window_s) - tol;
    const int64_t hi = n.chunk.back() + tol;
    for (const auto& b : r_.backwards) {
      const bool touches = (b.previous_ns >= lo && b.previous_ns <= hi) || (b.stamp_ns >= lo && b.stamp_ns <= hi);
      if (touches) return true;
    }
    return false;
  }
  bool commands_present(const Needs& n) const {
    for (int64_t t : n.history)
      if (!within(r_.command.stamps, t, half_tick())) return false;
    for (size_t k = 0; k + 1 < n.chunk.size(); ++k)  // step A is a pose, not a command
      if (!within(r_.command.stamps, n.chunk[k], half_tick())) return false;
    return true;
  }
  bool cameras_fresh(int64_t t0) const {
    for (const auto& cam : r_.camera) {
      const int64_t i = last_at_or_before(cam.stamps, t0);
      if (i < 0 || t0 - cam.stamps[i] > seconds_ns(c_.camera_max_age_s)) return false;
    }
    return true;
  }
  bool lidars_full(int64_t t0) const {
    const int64_t lo = t0 - seconds_ns(c_.lidar_window_s);
    for (const auto& lidar : r_.lidar) {
      const int64_t last = last_at_or_before(lidar.stamps, t0);
      const int64_t before = last_at_or_before(lidar.stamps, lo);  // stamps <= lo are outside (open interval)
      if (last - before < c_.min_lidar_sweeps) return false;
    }
    return true;
  }
  bool sensors_near(int64_t t0, const Needs& n) const {
    const int64_t tol = seconds_ns(c_.sensor_tolerance_s);
    std::vector<int64_t> state_ticks = n.history;
    state_ticks.push_back(t0);
    for (int64_t t : state_ticks) {
      for (const auto& imu : r_.imu)
        if (!within(imu.stamps, t, tol)) return false;
    }
    for (int64_t t : state_ticks)
      if (!within(r_.odom.stamps, t, tol)) return false;
    for (int64_t t : n.chunk)
      if (!within(r_.odom.stamps, t, tol)) return false;
    return within(r_.joints.stamps, t0, tol);
  }

  const Recording& r_;
  const DataConfig& c_;
  int64_t dt_;
};

}  // namespace

namespace {

// The live rules of decide_live (sync.h), each returning "" or its reason.
class LiveRules {
 public:
  LiveRules(const Recording& r, const DataConfig& c, int64_t t0) : r_(r), c_(c), t0_(t0), n_(needs_of(t0, c)) {
    n_.chunk.resize(1);  // t0 only
  }

  std::string backwards() const {
    const int64_t tol = seconds_ns(c_.sensor_tolerance_s);
    const int64_t lo = (n_.history.empty() ? t0_ : n_.history.front()) - seconds_ns(c_.lidar_window_s) - tol;
    for (const auto& b : r_.backwards)
      if ((b.previous_ns >= lo && b.previous_ns <= t0_ + tol) || (b.stamp_ns >= lo && b.stamp_ns <= t0_ + tol))
        return b.topic + " stamp " + std::to_string(b.stamp_ns) + " after " + std::to_string(b.previous_ns);
    return "";
  }
  std::string cameras() const {
    for (int i = 0; i < Topics::kCameras; ++i)
      if (last_at_or_before(r_.camera[i].stamps, t0_) < 0) return std::string("no frame yet on ") + Topics::camera_compressed[i];
    return "";
  }
  std::string sensors() const {
    const int64_t tol = seconds_ns(c_.sensor_tolerance_s);
    for (size_t k = 0; k < n_.history.size(); ++k) {
      const int64_t t = n_.history[k];
      for (int i = 0; i < Topics::kImus; ++i)
        if (!within(r_.imu[i].stamps, t, tol)) return gap(Topics::imu[i], "history tick", t);
      if (!within(r_.odom.stamps, t, tol)) return gap(Topics::odom, "history tick", t);
    }
    const int64_t age = tick_ns(c_) + tol;
    for (int i = 0; i < Topics::kImus; ++i)
      if (!recent(r_.imu[i].stamps, age)) return gap(Topics::imu[i], "t0", t0_);
    if (!recent(r_.odom.stamps, age)) return gap(Topics::odom, "t0", t0_);
    if (!recent(r_.joints.stamps, age)) return gap(Topics::joints, "t0", t0_);
    return "";
  }

 private:
  // A sample within `age` before t0, or within tolerance around it.
  bool recent(const std::vector<int64_t>& stamps, int64_t age) const {
    const int64_t i = last_at_or_before(stamps, t0_);
    return (i >= 0 && t0_ - stamps[i] <= age) || within(stamps, t0_, seconds_ns(c_.sensor_tolerance_s));
  }
  std::string gap(const char* topic, const char* what, int64_t t) const {
    if (t == t0_)
      return std::string("no ") + topic + " sample at most " + std::to_string((tick_ns(c_) + seconds_ns(c_.sensor_tolerance_s)) / 1000000) +
             " ms before t0";
    return std::string("no ") + topic + " sample within " + std::to_string(seconds_ns(c_.sensor_tolerance_s) / 1000000) +
           " ms of the " + what + " t0 - " + std::to_string((t0_ - t) / 1000000) + " ms";
  }

  const Recording& r_;
  const DataConfig& c_;
  int64_t t0_;
  Needs n_;
};

}  // namespace

Discard decide_live(const Recording& r, const DataConfig& config, int64_t t0, std::string* detail) {
  const LiveRules rules(r, config, t0);
  std::string why;
  Discard reason = Discard::Kept;
  if (!r.calibration_problem.empty()) {
    why = r.calibration_problem;
    reason = Discard::Calibration;
  } else if (!(why = rules.backwards()).empty()) {
    reason = Discard::TimeBackwards;
  } else if (!(why = rules.cameras()).empty()) {
    reason = Discard::Camera;
  } else if (!(why = rules.sensors()).empty()) {
    reason = Discard::SensorGap;
  }
  if (detail) *detail = reason == Discard::Kept ? "" : std::string(discard_name(reason)) + ": " + why;
  return reason;
}

std::vector<TickDecision> sync_ticks(const Recording& r, const DataConfig& config) {
  std::vector<TickDecision> out;
  if (r.command.stamps.empty()) return out;
  Rules rules(r, config);
  out.reserve(r.command.size());
  for (int64_t t0 : r.command.stamps) out.push_back({t0, rules.decide(t0)});
  return out;
}

}  // namespace sensvla::data
