// The fault-spec parser of faults.h: split at commas, then each item at its
// first ':' (target), its '@' (kind | times) and the times at '-'. Numbers
// are plain decimals checked character by character before conversion, so
// "nan", "inf", "1e3", "0x10" and signs are rejected with the item named.
#include "runtime/faults.h"

#include <cmath>
#include <cstdlib>
#include <optional>
#include <string_view>

#include "core/error.h"

namespace sensvla::runtime {
namespace {

constexpr const char* kForm = "TARGET:KIND@START[-END]";

struct Target {
  const char* name;
  uint16_t streams;
  StreamKind kind;
};

constexpr uint16_t bit(StreamId s) { return static_cast<uint16_t>(1u << stream_index(s)); }

constexpr Target kTargets[] = {
    {"camera_front", bit(StreamId::CameraFront), StreamKind::Camera},
    {"camera_rear", bit(StreamId::CameraRear), StreamKind::Camera},
    {"cameras", static_cast<uint16_t>(bit(StreamId::CameraFront) | bit(StreamId::CameraRear)), StreamKind::Camera},
    {"lidar_front", bit(StreamId::LidarFront), StreamKind::Lidar},
    {"lidar_rear", bit(StreamId::LidarRear), StreamKind::Lidar},
    {"lidars", static_cast<uint16_t>(bit(StreamId::LidarFront) | bit(StreamId::LidarRear)), StreamKind::Lidar},
    {"imu_front", bit(StreamId::ImuFront), StreamKind::Imu},
    {"imu_rear", bit(StreamId::ImuRear), StreamKind::Imu},
    {"imu_cab", bit(StreamId::ImuCab), StreamKind::Imu},
    {"odom", bit(StreamId::Odom), StreamKind::Odom},
    {"joints", bit(StreamId::Joints), StreamKind::Joints},
};

// The one kind besides drop, freeze and delay that a target allows.
FaultKind special_kind(StreamKind k) {
  switch (k) {
    case StreamKind::Camera: return FaultKind::Black;
    case StreamKind::Lidar: return FaultKind::Sparse;
    default: return FaultKind::Nan;
  }
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

// Digits with at most one '.', at least one digit; nullopt otherwise or
// when the value is not finite.
std::optional<double> plain_decimal(std::string_view s) {
  int digits = 0, dots = 0;
  for (char c : s) {
    if (c >= '0' && c <= '9') {
      ++digits;
    } else if (c == '.') {
      ++dots;
    } else {
      return std::nullopt;
    }
  }
  if (digits == 0 || dots > 1) return std::nullopt;
  const double v = std::strtod(std::string(s).c_str(), nullptr);
  if (!std::isfinite(v)) return std::nullopt;
  return v;
}

class ItemParser {
 public:
  ItemParser(const std::string& where, int index, std::string_view item) : where_(where), index_(index), item_(item) {}

  Fault parse() const {
    const size_t colon = item_.find(':');
    if (colon == std::string_view::npos) fail("lacks ':KIND' (expected " + std::string(kForm) + ")");
    const size_t at = item_.find('@');
    if (at == std::string_view::npos || at < colon) fail("lacks '@START' (expected " + std::string(kForm) + ")");
    if (item_.find('@', at + 1) != std::string_view::npos) {
      fail("has more than one '@' (expected " + std::string(kForm) + ")");
    }
    const Target& target = find_target(item_.substr(0, colon));
    Fault f;
    f.target = target.name;
    f.streams = target.streams;
    parse_kind(item_.substr(colon + 1, at - colon - 1), target, &f);
    parse_times(item_.substr(at + 1), &f);
    return f;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(Error::Kind::BadInput,
                where_ + ": item " + std::to_string(index_) + " '" + std::string(item_) + "' " + what);
  }

  const Target& find_target(std::string_view name) const {
    for (const Target& t : kTargets) {
      if (name == t.name) return t;
    }
    std::string names;
    for (const Target& t : kTargets) names += std::string(names.empty() ? "" : ", ") + t.name;
    fail("has unknown target '" + std::string(name) + "' (expected one of " + names + ")");
  }

  void parse_kind(std::string_view kind, const Target& target, Fault* f) const {
    const FaultKind special = special_kind(target.kind);
    const std::string allowed = std::string("drop, freeze, ") + fault_kind_name(special) + " or delay:MS";
    if (kind.substr(0, 6) == "delay:" || kind == "delay") {
      const std::optional<double> ms = kind.size() > 6 ? plain_decimal(kind.substr(6)) : std::nullopt;
      if (!ms || *ms <= 0 || *ms > 1e9) {
        fail("has delay '" + std::string(kind) +
             "' (expected delay:MS with MS a positive number of milliseconds, e.g. delay:150)");
      }
      f->kind = FaultKind::Delay;
      f->delay_ns = static_cast<int64_t>(std::llround(*ms * 1e6));
      return;
    }
    for (int k = 0; k < kFaultKinds; ++k) {
      const auto fk = static_cast<FaultKind>(k);
      if (fk == FaultKind::Delay || kind != fault_kind_name(fk)) continue;
      if (fk != FaultKind::Drop && fk != FaultKind::Freeze && fk != special) {
        fail("has kind '" + std::string(kind) + "', which does not apply to " + target.name + " (expected " +
             allowed + ")");
      }
      f->kind = fk;
      return;
    }
    fail("has unknown kind '" + std::string(kind) + "' (expected " + allowed + " for " + target.name + ")");
  }

  int64_t seconds(std::string_view text, const char* name) const {
    const std::optional<double> v = plain_decimal(text);
    // 9e9 s keeps the nanoseconds inside int64 (a bound no episode meets).
    if (!v || *v > 9e9) {
      fail(std::string("has ") + name + " '" + std::string(text) +
           "' (expected a non-negative number of seconds, e.g. 12 or 12.5)");
    }
    return static_cast<int64_t>(std::llround(*v * 1e9));
  }

  void parse_times(std::string_view times, Fault* f) const {
    const size_t dash = times.find('-');
    f->start_ns = seconds(times.substr(0, dash), "START");
    if (dash == std::string_view::npos) return;
    f->end_ns = seconds(times.substr(dash + 1), "END");
    if (f->end_ns <= f->start_ns) {
      fail("has END " + std::string(times.substr(dash + 1)) + " not after START " + std::string(times.substr(0, dash)) +
           " (expected START < END)");
    }
  }

  const std::string& where_;
  int index_;
  std::string_view item_;
};

}  // namespace

const char* fault_kind_name(FaultKind kind) {
  switch (kind) {
    case FaultKind::Drop: return "drop";
    case FaultKind::Freeze: return "freeze";
    case FaultKind::Black: return "black";
    case FaultKind::Sparse: return "sparse";
    case FaultKind::Nan: return "nan";
    case FaultKind::Delay: return "delay";
  }
  return "?";
}

FaultPlan FaultPlan::parse(const std::string& spec, const std::string& where) {
  FaultPlan plan;
  plan.spec_ = spec;
  std::string_view rest = spec;
  if (trim(rest).empty()) return plan;
  int index = 0;
  while (true) {
    const size_t comma = rest.find(',');
    const std::string_view item = trim(rest.substr(0, comma));
    ++index;
    if (item.empty()) {
      throw Error(Error::Kind::BadInput, where + ": item " + std::to_string(index) + " is empty (expected " + kForm +
                      " items separated by single commas)");
    }
    plan.faults_.push_back(ItemParser(where, index, item).parse());
    if (comma == std::string_view::npos) break;
    rest.remove_prefix(comma + 1);
  }
  return plan;
}

ActiveFaults FaultPlan::active(StreamId stream, int64_t since_start_ns) const noexcept {
  ActiveFaults out;
  for (const Fault& f : faults_) {
    if (!f.covers(stream) || !f.active_at(since_start_ns)) continue;
    out.kinds = static_cast<uint8_t>(out.kinds | (1u << static_cast<int>(f.kind)));
    if (f.kind == FaultKind::Delay && f.delay_ns > out.delay_ns) out.delay_ns = f.delay_ns;
  }
  return out;
}

}  // namespace sensvla::runtime
