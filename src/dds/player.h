// Publishes an MCAP recording on the ROS 2 wire with its original timing
// (`sensvla bridge --mcap`): every selected channel becomes a writer on its
// topic with the topic table's QoS, and each message is written when its
// log time, scaled by the rate, comes due on the wall clock:
//
//   due(m) = t_start + (log_time(m) − log_time(first) + loop · loop_span) / rate
//
// `rate` 2 plays twice as fast; 0 plays as fast as the wire takes it (a
// throughput measurement). A loop restarts the file; its log times continue
// after `loop_span` = the recording's span plus the shortest mean message
// interval of its topics, so periodic streams stay periodic at the seam.
//
// Payloads are published exactly as recorded (the record/replay round trip
// is bit-identical) unless `restamp`: the header stamp of every type that
// starts with a std_msgs/Header is moved onto the wall clock,
//   stamp' = t_start_system + (stamp − log_time(first) + loop · loop_span) / rate,
// the only bytes changed, so a live node (which judges staleness by stamps,
// SPEC §10) accepts a replayed recording. /tf_static and /task/prompt keep
// their stamps. Every payload is checked before it is published
// (payload.h); a malformed one is skipped and counted, never sent.
//
// By default every CDR channel of the file is played except the node's
// outputs (/vehicle/command, /runtime/status, /policy/path): a replay feeds a
// node, which publishes those itself. Torch-free; no Fast DDS header.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dds/participant.h"

namespace sensvla::dds {

struct PlayerOptions {
  std::string mcap;
  double rate = 1.0;          // 0: as fast as possible
  bool loop = false;
  double duration_s = 0;      // wall-time bound; 0: the file once (or forever with loop)
  std::vector<std::string> topics;  // empty: every CDR topic but the node's outputs
  bool restamp = false;
  int wait_for_subscribers = 0;  // before the first message, this many readers on every topic
  double wait_timeout_s = 10;
  ParticipantOptions participant;
  const std::atomic<bool>* stop = nullptr;  // set from a signal handler: stop soon
  // Called about once a second with the report so far, and once at the end.
  std::function<void(const struct PlayerReport&)> on_progress;
};

struct PlayerTopic {
  std::string topic, type;
  Qos qos;
  uint64_t messages = 0, bytes = 0;  // published
  uint64_t malformed = 0;            // skipped: failed the payload check
  uint64_t write_failures = 0;       // Fast DDS refused
  int matched_readers = 0;           // at the end
};

struct PlayerReport {
  std::string mcap;
  int domain = 0;
  double rate = 1;
  int loops = 0;                 // passes started over the file
  uint64_t messages = 0, bytes = 0;
  uint64_t malformed = 0, write_failures = 0;
  double wall_s = 0;             // from the first message's due time to the last write
  double recording_s = 0;        // recording time played (log-time span covered)
  double recording_bytes_per_s = 0;    // the recording's own real-time data rate
  double recording_messages_per_s = 0;
  double lateness_p50_ms = 0, lateness_p99_ms = 0, lateness_max_ms = 0;  // write − due (paced runs)
  bool stopped = false;          // ended by the stop flag
  std::vector<PlayerTopic> topics;

  double messages_per_s() const { return wall_s > 0 ? messages / wall_s : 0; }
  double bytes_per_s() const { return wall_s > 0 ? bytes / wall_s : 0; }
  // Recording seconds per wall second (1 = real time).
  double realtime_factor() const { return wall_s > 0 ? recording_s / wall_s : 0; }
};

// Plays the recording; throws BadInput for a file that is not MCAP, a
// requested topic it lacks, a channel whose type disagrees with the topic
// table, or a bad option, and Error when the subscribers waited for do not
// come.
PlayerReport play_recording(const PlayerOptions& options);

nlohmann::json to_json(const PlayerReport& report);

}  // namespace sensvla::dds
