// Fault injection specs (SPEC §10, `--faults`): a comma-separated list of
//
//   TARGET:KIND@START[-END]        e.g.  cameras:black@10-20,odom:delay:150@30
//
// TARGET  camera_front camera_rear cameras lidar_front lidar_rear lidars
//         imu_front imu_rear imu_cab odom joints
// KIND    drop      no messages                         (every target)
//         freeze    the last message repeated, new stamps (every target)
//         black     black frames                        (cameras)
//         sparse    95 % of the points removed          (lidars)
//         nan       NaN values                          (IMUs, odometry, joints)
//         delay:MS  messages arrive MS milliseconds late (every target; MS > 0)
// START, END  seconds from the episode start, plain decimals (12, 12.5);
//         the fault is active on [START, END), END omitted = to the end.
//
// Faults may overlap; active() reports every kind active on a stream at a
// time, and the injector (the closed-loop harness) decides how they combine.
// Items are trimmed of surrounding spaces; an empty spec means no faults.
// A malformed spec throws BadInput (core/error.h) with one line naming the
// item (1-based, as written) and what was expected. Torch-free.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "runtime/streams.h"

namespace sensvla::runtime {

enum class FaultKind : uint8_t { Drop, Freeze, Black, Sparse, Nan, Delay };
inline constexpr int kFaultKinds = 6;
// "drop", "freeze", "black", "sparse", "nan", "delay".
const char* fault_kind_name(FaultKind kind);

inline constexpr int64_t kForeverNs = std::numeric_limits<int64_t>::max();

struct Fault {
  std::string target;          // as written ("cameras")
  uint16_t streams = 0;        // bit stream_index(s) for every stream the target names
  FaultKind kind = FaultKind::Drop;
  int64_t start_ns = 0;        // since the episode start
  int64_t end_ns = kForeverNs; // exclusive; kForeverNs when END was omitted
  int64_t delay_ns = 0;        // Delay only
  bool covers(StreamId s) const { return (streams >> stream_index(s)) & 1u; }
  bool active_at(int64_t since_start_ns) const { return since_start_ns >= start_ns && since_start_ns < end_ns; }
};

// The faults active on one stream at one time.
struct ActiveFaults {
  uint8_t kinds = 0;     // bit per FaultKind
  int64_t delay_ns = 0;  // the largest active delay (0 without one)
  bool any() const { return kinds != 0; }
  bool has(FaultKind k) const { return (kinds >> static_cast<int>(k)) & 1u; }
};

class FaultPlan {
 public:
  FaultPlan() = default;  // no faults
  // `where` starts every error message ("--faults").
  static FaultPlan parse(const std::string& spec, const std::string& where = "--faults");

  ActiveFaults active(StreamId stream, int64_t since_start_ns) const noexcept;

  bool empty() const { return faults_.empty(); }
  const std::vector<Fault>& faults() const { return faults_; }
  const std::string& spec() const { return spec_; }  // as given

 private:
  std::vector<Fault> faults_;
  std::string spec_;
};

}  // namespace sensvla::runtime
