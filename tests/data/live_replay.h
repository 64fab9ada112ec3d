// Replaying a recording file into a data::LiveRecording the way the
// runtime's subscriptions would deliver it: every message in memory, then
// added in log-time order (ties in file order) up to a given log time.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "data/live_recording.h"
#include "io/mcap_reader.h"

namespace sensvla::testing {

struct LoggedMessage {
  std::string topic;
  uint64_t log_time = 0;
  std::shared_ptr<const std::vector<uint8_t>> bytes;
};

inline std::vector<LoggedMessage> read_messages(const std::string& path,
                                                io::ReadOptions::Order order = io::ReadOptions::Order::LogTime) {
  std::vector<LoggedMessage> out;
  io::ReadOptions read;
  read.order = order;
  io::McapReader::open(path)->read_messages(read, [&](const io::MessageView& m) {
    out.push_back({m.channel->topic, m.log_time, std::make_shared<const std::vector<uint8_t>>(m.data, m.data + m.size)});
  });
  return out;
}

// Adds messages[*next...] while their log time is <= until; advances *next.
inline void replay_until(const std::vector<LoggedMessage>& messages, uint64_t until, size_t* next,
                         data::LiveRecording* live) {
  for (; *next < messages.size() && messages[*next].log_time <= until; ++*next)
    live->add(messages[*next].topic, messages[*next].log_time, messages[*next].bytes);
}

}  // namespace sensvla::testing
