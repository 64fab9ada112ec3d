// Records what arrives on ROS 2 topics into an MCAP file (`sensvla
// record`), the shape our recordings have: one ros2msg schema per type with
// its full definition (io/msg_definitions.h), one "cdr" channel per topic,
// the payload bytes as received.
//
//   Fast DDS receive threads ── callback: copy the sample ──► queue ──► this
//   thread: McapWriter::write_message (log_time = receive time, publish_time
//   = the writer's source timestamp)
//
// The callbacks only copy into a queue, so a chunk being compressed never
// holds up a receive thread (a best-effort sample arriving meanwhile would
// be lost); a queue past `max_queue_bytes` drops new samples and counts
// them. Samples are checked like any received sample (participant.h) and
// malformed ones are counted, not recorded. Readers use the topic's QoS
// (best-effort for sensors, reliable where the table says so, transient-local
// for /tf_static so a latched transform recorded after its publisher
// started is still caught) with a deeper history, so a burst is not
// overwritten before it is taken.
//
// Output is atomic (io::McapWriter's file sink: nothing under the name
// until the file is complete). Recording ends after `duration_s` or when
// the stop flag is set; the file then holds every sample taken until then.
// Torch-free; no Fast DDS header.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "dds/participant.h"

namespace sensvla::dds {

struct RecorderOptions {
  std::vector<TopicSpec> topics;
  std::string out;
  double duration_s = 0;  // > 0 required
  ParticipantOptions participant;
  int depth = 64;                        // reader history depth
  size_t max_queue_bytes = 512u << 20;   // received, not yet written
  const std::atomic<bool>* stop = nullptr;
  // Called about once a second with the report so far.
  std::function<void(const struct RecorderReport&)> on_progress;
  // Called once the readers exist (recording has begun), with the domain.
  std::function<void(int domain)> on_start;
};

struct RecorderTopic {
  std::string topic, type;
  Qos qos;
  uint64_t messages = 0, bytes = 0;  // written to the file
  uint64_t malformed = 0, oversize = 0, lost = 0, dropped_backlog = 0;
  int matched_writers = 0;  // at the end
  std::string last_error;
};

struct RecorderReport {
  std::string out;
  int domain = 0;
  double wall_s = 0;
  uint64_t messages = 0, bytes = 0;
  uint64_t file_bytes = 0;
  int64_t first_receive_ns = 0, last_receive_ns = 0;  // 0 when nothing came
  bool stopped = false;  // ended by the stop flag
  std::vector<RecorderTopic> topics;
};

// "T1,T2=pkg/msg/Type,..." (a type is needed for topics outside the table;
// "all" = every known topic) -> specs. BadInput on an empty list, a bad
// name or a type that contradicts the table.
std::vector<TopicSpec> parse_topic_list(const std::string& list);

RecorderReport record_topics(const RecorderOptions& options);

nlohmann::json to_json(const RecorderReport& report);

}  // namespace sensvla::dds
