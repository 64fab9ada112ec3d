// inspect_mcap(): one log-time-ordered pass over every message.
#include "io/inspect.h"

#include <map>

#include "core/error.h"
#include "io/ros_messages.h"

namespace sensvla::io {

InspectReport inspect_mcap(const std::string& path, const InspectOptions& options) {
  ReaderOptions reader_options;
  reader_options.force_linear_scan = options.scan;
  McapReader reader(open_file_source(path), reader_options);
  InspectReport report;
  report.path = path;
  report.profile = reader.header().profile;
  report.library = reader.header().library;
  report.indexed = reader.indexed();
  report.chunk_count = reader.chunk_indexes().size();

  std::map<std::string, TopicSummary> topics;
  std::vector<Problem> decode_problems;
  reader.read_messages({}, [&](const MessageView& m) {
    TopicSummary& t = topics[m.channel->topic];
    if (t.message_count == 0) {
      t.topic = m.channel->topic;
      t.schema = m.schema ? m.schema->name : "";
      t.message_encoding = m.channel->message_encoding;
      t.first_ns = m.log_time;
    } else if (m.log_time > t.last_ns) {
      t.max_gap_ns = std::max(t.max_gap_ns, m.log_time - t.last_ns);
    }
    t.last_ns = std::max(t.last_ns, m.log_time);
    t.message_count++;
    if (report.message_count == 0 || m.log_time < report.start_ns) report.start_ns = m.log_time;
    report.end_ns = std::max(report.end_ns, m.log_time);
    report.message_count++;
    if (options.decode && m.schema && m.channel->message_encoding == "cdr" && is_known_type(m.schema->name)) {
      try {
        decode_to_json(m.schema->name, m.data, m.size);
      } catch (const Error& e) {
        decode_problems.push_back({m.end_offset, m.channel->topic + " log_time " + std::to_string(m.log_time) + ": " + e.what()});
      }
    }
  });
  for (auto& [name, t] : topics) {
    if (t.message_count > 1 && t.last_ns > t.first_ns) {
      t.rate_hz = static_cast<double>(t.message_count - 1) * 1e9 / static_cast<double>(t.last_ns - t.first_ns);
    }
    report.topics.push_back(t);
  }
  report.metadata = reader.metadata();
  for (const auto& a : reader.attachments()) {
    report.attachments.push_back({0, 0, a.log_time, a.create_time, a.data.size(), a.name, a.media_type});
  }
  report.problems = reader.problems();
  report.problems.insert(report.problems.end(), decode_problems.begin(), decode_problems.end());
  return report;
}

nlohmann::json to_json(const InspectReport& report) {
  nlohmann::json topics = nlohmann::json::array();
  for (const auto& t : report.topics) {
    topics.push_back({{"topic", t.topic},
                      {"schema", t.schema},
                      {"message_encoding", t.message_encoding},
                      {"message_count", t.message_count},
                      {"start_ns", t.first_ns},
                      {"end_ns", t.last_ns},
                      {"rate_hz", t.rate_hz},
                      {"max_gap_ns", t.max_gap_ns}});
  }
  // Metadata records keyed by name; a repeated name keeps the last record.
  nlohmann::json metadata = nlohmann::json::object();
  for (const auto& m : report.metadata) metadata[m.name] = m.metadata;
  nlohmann::json attachments = nlohmann::json::array();
  for (const auto& a : report.attachments) {
    attachments.push_back({{"name", a.name}, {"media_type", a.media_type}, {"size", a.data_size}, {"log_time", a.log_time}});
  }
  nlohmann::json problems = nlohmann::json::array();
  for (const auto& p : report.problems) problems.push_back({{"offset", p.offset}, {"message", p.message}});
  return {{"path", report.path},
          {"profile", report.profile},
          {"library", report.library},
          {"indexed", report.indexed},
          {"start_ns", report.start_ns},
          {"end_ns", report.end_ns},
          {"message_count", report.message_count},
          {"chunk_count", report.chunk_count},
          {"topics", topics},
          {"metadata", metadata},
          {"attachments", attachments},
          {"problems", problems}};
}

}  // namespace sensvla::io
