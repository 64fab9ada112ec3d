// A recording that grows as the messages arrive: the closed-loop runtime's
// view of its subscriptions, from which each tick's observation is built by
// the dataset's own code (RecordingBuilder decodes, SampleAssembler
// assembles), so a live sample and a training sample at the same tick and
// with the same messages are equal bit for bit.
//
//   add(topic, log time, CDR) --RecordingBuilder--> recording() series
//                                \--heavy--> payload store (by MessageRef)
//   message_source() -- the store, for SampleAssembler (assembler.h)
//   prune(horizon(config, t0)) -- drops what no tick >= t0 can need
//
// Stamps may arrive slightly out of order per topic: each series stays
// sorted (the entry is filed at its stamp's place) and the step is kept in
// `backwards` with the meaning it has in a file, a stamp lower than the
// stream's previous arrival (the recorder writes in arrival order), so the
// time_backwards rule refuses the same ticks live as the index discards.
// Heavy payloads (camera frames, lidar sweeps) are held by shared_ptr, not
// copied, when given as one; each arrival gets the next number as its
// MessageRef::sequence (it wraps after 2^32 messages, weeks at our rates).
//
// Pruning rule: a tick t0 reads nothing older than its oldest history tick
// t0 - L*hs ticks (state: nearest IMU, bracketing odometry), its lidar
// window (t0 - lidar_window_s, t0] and, for time_backwards, steps down to
// the history tick less the lidar window and the sensor tolerance.
// horizon(config, t0) is that last bound less one control tick of margin;
// prune(h) removes every series entry older than h except the newest such
// entry (the lower neighbour a lookup just above h needs, and the frame /
// prompt still active), their payloads, and the backwards steps entirely
// older than h. So every stream keeps at least its newest entry, and
// lookups at or after h see the same neighbours as without pruning.
//
// Calibration (/tf_static, camera_info) is resolved when it arrives:
// `frames` and `calibration_problem` are current after every add. Problem
// lines grow `problems`; take_problems() hands them over. Torch-free; not
// thread-safe: add, prune and assembly run on one thread (or under the
// caller's lock).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "data/assembler.h"
#include "data/recording.h"
#include "data/recording_builder.h"

namespace sensvla::data {

class LiveRecording {
 public:
  using Payload = std::shared_ptr<const std::vector<uint8_t>>;

  // `name` and `task_group` stand for the file name and the scenario of a
  // recording (the sample's sequence and task group); path is "live:<name>".
  explicit LiveRecording(std::string name = "live", std::string task_group = "");
  ~LiveRecording();
  LiveRecording(const LiveRecording&) = delete;
  LiveRecording& operator=(const LiveRecording&) = delete;

  // Decodes and files one message; one that does not decode is a problem
  // line and is dropped (never an exception). Kept heavy messages hold
  // `payload` itself.
  void add(const std::string& topic, uint64_t log_time, Payload payload);
  // The same; the bytes are copied only when the message is kept as heavy.
  void add(const std::string& topic, uint64_t log_time, const uint8_t* data, size_t size);

  // Oldest stamp (ns) an observation at t0 or later can read (see above).
  static int64_t horizon(const DataConfig& config, int64_t t0);
  // Drops what is older than `older_than_ns` under the rule above.
  void prune(int64_t older_than_ns);

  const Recording& recording() const { return *recording_; }
  std::shared_ptr<const Recording> shared_recording() const { return recording_; }
  // The payload store as SampleAssembler's source; it shares the store, so
  // it stays valid after this object is gone (and sees later adds).
  std::unique_ptr<MessageSource> message_source() const;

  size_t payload_count() const;
  size_t payload_bytes() const;
  std::vector<std::string> take_problems();

  struct Store;  // live_recording.cpp

 private:
  std::shared_ptr<Recording> recording_;
  RecordingBuilder builder_;
  std::shared_ptr<Store> store_;
  uint32_t next_sequence_ = 0;
};

}  // namespace sensvla::data
