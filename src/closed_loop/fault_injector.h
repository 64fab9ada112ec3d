// Fault injection into the sensor streams the runtime sees (SPEC §10
// `--faults`, runtime/faults.h): between the simulator (or a recording) and
// the runtime, every message of a watched stream passes through here and
// comes out as the faulted stream would deliver it.
//
//   drop      the message is not delivered
//   freeze    the last message before the fault is delivered again, with the
//             new message's stamp (a driver that keeps republishing a frozen
//             buffer); no earlier message: dropped
//   black     cameras: a black JPEG (or rgb8 Image) of the same size
//   sparse    lidars: 95 % of the points removed (every 20th kept)
//   nan       IMU, odometry, joints: the numeric fields set to NaN
//   delay:MS  delivered MS later than it arrived
//
// A fault is active for a message when its header stamp (acquisition time)
// minus the episode start lies in [START, END). Kinds combine in the order
// drop, freeze, black/sparse/nan, delay. Messages of other topics (prompt,
// calibration) pass unchanged. Released messages come in arrival order
// (ties: push order). Not thread-safe.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "runtime/faults.h"

namespace sensvla::loop {

using Payload = std::shared_ptr<const std::vector<uint8_t>>;

struct WireMessage {
  std::string topic;
  int64_t stamp_ns = 0;    // header stamp (acquisition time); 0 for header-less messages
  int64_t arrival_ns = 0;  // when it reaches the subscriber
  Payload data;            // CDR bytes
};

struct FaultCounters {
  int64_t dropped = 0, frozen = 0, blackened = 0, sparsified = 0, poisoned = 0, delayed = 0;
};

// Rewrites the std_msgs/Header stamp that opens a CDR payload (after the
// 4-byte encapsulation header). BadInput when the payload is too short.
std::vector<uint8_t> with_stamp(const std::vector<uint8_t>& cdr, int64_t stamp_ns);

class FaultInjector {
 public:
  FaultInjector(runtime::FaultPlan plan, int64_t episode_start_ns);

  void push(WireMessage message);
  // Appends the messages with arrival <= now_ns, in arrival order.
  void release(int64_t now_ns, std::vector<WireMessage>* out);

  const FaultCounters& counters() const { return counters_; }
  const runtime::FaultPlan& plan() const { return plan_; }

 private:
  Payload apply(runtime::StreamId stream, const runtime::ActiveFaults& f, const WireMessage& m);
  Payload black_frame(const WireMessage& m);
  Payload sparse_sweep(const WireMessage& m);
  Payload poisoned(runtime::StreamId stream, const WireMessage& m);

  runtime::FaultPlan plan_;
  int64_t start_ns_;
  std::map<std::tuple<int64_t, uint64_t>, WireMessage> queue_;
  uint64_t order_ = 0;
  std::map<std::string, Payload> last_healthy_;  // per topic, before a freeze
  std::map<std::tuple<int, int>, Payload> black_jpeg_;  // by (width, height): the JPEG bytes
  FaultCounters counters_;
};

}  // namespace sensvla::loop
