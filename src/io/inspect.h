// What an MCAP recording holds, for `sensvla inspect`: per-topic counts,
// rates and largest gaps computed from the messages themselves (not trusted
// from the Statistics record), metadata records, and every problem the
// reader reported.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/mcap_reader.h"

namespace sensvla::io {

struct TopicSummary {
  std::string topic, schema, message_encoding;
  uint64_t message_count = 0;
  uint64_t first_ns = 0, last_ns = 0;
  double rate_hz = 0;       // (count - 1) / (last - first); 0 with fewer than two messages
  uint64_t max_gap_ns = 0;  // largest log_time step between consecutive messages
};

struct InspectReport {
  std::string path, profile, library;
  bool indexed = false;  // summary with chunk indexes was used
  uint64_t start_ns = 0, end_ns = 0, message_count = 0, chunk_count = 0;
  std::vector<TopicSummary> topics;  // sorted by topic
  std::vector<Metadata> metadata;
  std::vector<AttachmentIndex> attachments;  // offset, length, names, data_size
  std::vector<Problem> problems;
};

struct InspectOptions {
  bool decode = false;  // decode every message of a known type; failures become problems
  bool scan = false;    // ignore the summary
};

// Throws BadInput only when the file is not MCAP at all.
InspectReport inspect_mcap(const std::string& path, const InspectOptions& options = {});
nlohmann::json to_json(const InspectReport& report);

}  // namespace sensvla::io
