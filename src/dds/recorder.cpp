// Wire → MCAP (recorder.h).
#include "dds/recorder.h"

#include <chrono>
#include <cstdio>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <map>
#include <set>

#include "core/error.h"
#include "core/log.h"
#include "io/mcap_writer.h"
#include "io/msg_definitions.h"
#include "io/ros_messages.h"

namespace sensvla::dds {

namespace {

using Steady = std::chrono::steady_clock;

std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

struct Item {
  size_t topic = 0;
  int64_t receive_ns = 0, source_ns = 0;
  std::vector<uint8_t> bytes;
};

bool has_definition(const std::string& type) {
  try {
    io::msg_definition(type);
    return true;
  } catch (const Error&) {
    return false;
  }
}

class Recorder {
 public:
  explicit Recorder(const RecorderOptions& o) : o_(o) {
    if (!(o.duration_s > 0)) throw_bad_input("--duration " + format_number(o.duration_s) + ": expected > 0 seconds");
    if (o.topics.empty()) throw_bad_input("record: no topic to record");
    std::set<std::string> seen;
    for (const auto& t : o.topics) {
      if (!seen.insert(t.topic).second) throw_bad_input("record: topic " + t.topic + " listed twice");
    }
    report_.out = o.out;
  }

  RecorderReport run() {
    io::McapWriter writer(o_.out);
    for (const auto& t : o_.topics) {
      RecorderTopic rt;
      rt.topic = t.topic, rt.type = t.type, rt.qos = t.qos;
      report_.topics.push_back(rt);
      if (has_definition(t.type)) {
        channels_.push_back(io::add_ros2_channel(writer, t.topic, t.type));
      } else {
        SENSVLA_LOG(Warn) << "record: no definition of " << t.type << " is built in; its schema is left empty";
        channels_.push_back(writer.add_channel(writer.add_schema(t.type, "ros2msg", ""), t.topic, "cdr"));
      }
    }
    {
      Participant participant(o_.participant);
      report_.domain = participant.domain();
      std::vector<Reader> readers;
      ReaderOptions ro;
      ro.depth = o_.depth;
      for (size_t i = 0; i < o_.topics.size(); ++i) {
        readers.push_back(participant.create_reader(o_.topics[i], [this, i](const Sample& s) { enqueue(i, s); }, ro));
      }
      if (o_.on_start) o_.on_start(report_.domain);
      pump(writer);
      for (size_t i = 0; i < readers.size(); ++i) collect(readers[i], &report_.topics[i]);
      readers.clear();  // no callback runs past this point
    }
    drain(writer);
    writer.close();
    report_.file_bytes = writer.bytes_written();
    report_.wall_s = std::chrono::duration<double>(Steady::now() - start_).count();
    return report_;
  }

 private:
  void enqueue(size_t topic, const Sample& s) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (queued_bytes_ + s.size > o_.max_queue_bytes) {
      ++backlog_drops_[topic];
      return;
    }
    queue_.push_back({topic, s.receive_ns, s.source_ns, std::vector<uint8_t>(s.data, s.data + s.size)});
    queued_bytes_ += s.size;
    cv_.notify_one();
  }

  // Writes what arrives until the duration has passed or a stop is requested.
  void pump(io::McapWriter& writer) {
    start_ = Steady::now();
    const auto end = start_ + std::chrono::duration_cast<Steady::duration>(std::chrono::duration<double>(o_.duration_s));
    auto next_progress = start_ + std::chrono::seconds(1);
    std::deque<Item> batch;
    for (;;) {
      if (o_.stop != nullptr && o_.stop->load(std::memory_order_relaxed)) {
        report_.stopped = true;
        return;
      }
      const auto now = Steady::now();
      if (now >= end) return;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait_until(lock, std::min(end, now + std::chrono::milliseconds(50)), [&] { return !queue_.empty(); });
        batch.swap(queue_);
        queued_bytes_ = 0;
      }
      write(writer, &batch);
      if (o_.on_progress && Steady::now() >= next_progress) {
        next_progress += std::chrono::seconds(1);
        report_.wall_s = std::chrono::duration<double>(Steady::now() - start_).count();
        o_.on_progress(report_);
      }
    }
  }

  void drain(io::McapWriter& writer) {
    std::deque<Item> batch;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      batch.swap(queue_);
      queued_bytes_ = 0;
    }
    write(writer, &batch);
  }

  void write(io::McapWriter& writer, std::deque<Item>* batch) {
    for (const Item& item : *batch) {
      writer.write_message(channels_[item.topic], static_cast<uint64_t>(item.receive_ns),
                           static_cast<uint64_t>(item.source_ns), item.bytes.data(), item.bytes.size());
      RecorderTopic& t = report_.topics[item.topic];
      ++t.messages;
      t.bytes += item.bytes.size();
      ++report_.messages;
      report_.bytes += item.bytes.size();
      if (report_.first_receive_ns == 0 || item.receive_ns < report_.first_receive_ns) {
        report_.first_receive_ns = item.receive_ns;
      }
      report_.last_receive_ns = std::max(report_.last_receive_ns, item.receive_ns);
    }
    batch->clear();
  }

  void collect(const Reader& reader, RecorderTopic* t) {
    const ReaderStats s = reader.stats();
    t->malformed = s.malformed;
    t->oversize = s.oversize;
    t->lost = s.lost;
    t->last_error = s.last_error;
    t->matched_writers = reader.matched_writers();
    std::lock_guard<std::mutex> lock(mutex_);
    t->dropped_backlog = backlog_drops_[static_cast<size_t>(t - report_.topics.data())];
  }

  RecorderOptions o_;
  RecorderReport report_;
  std::vector<uint16_t> channels_;  // MCAP channel id by topic index
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Item> queue_;
  size_t queued_bytes_ = 0;
  std::map<size_t, uint64_t> backlog_drops_;
  Steady::time_point start_;
};

}  // namespace

std::vector<TopicSpec> parse_topic_list(const std::string& list) {
  std::vector<TopicSpec> out;
  if (list == "all") return known_topics();
  size_t pos = 0;
  while (pos <= list.size()) {
    size_t comma = list.find(',', pos);
    if (comma == std::string::npos) comma = list.size();
    const std::string item = list.substr(pos, comma - pos);
    pos = comma + 1;
    if (item.empty()) {
      if (comma == list.size() && !out.empty()) break;
      throw_bad_input("--topics '" + list + "': empty topic name");
    }
    const size_t eq = item.find('=');
    out.push_back(eq == std::string::npos ? topic_spec(item) : topic_spec(item.substr(0, eq), item.substr(eq + 1)));
  }
  return out;
}

RecorderReport record_topics(const RecorderOptions& options) { return Recorder(options).run(); }

nlohmann::json to_json(const RecorderReport& r) {
  nlohmann::json topics = nlohmann::json::array();
  for (const auto& t : r.topics) {
    topics.push_back({{"topic", t.topic},
                      {"type", t.type},
                      {"qos", to_string(t.qos)},
                      {"messages", t.messages},
                      {"bytes", t.bytes},
                      {"malformed", t.malformed},
                      {"oversize", t.oversize},
                      {"lost", t.lost},
                      {"dropped_backlog", t.dropped_backlog},
                      {"matched_writers", t.matched_writers},
                      {"last_error", t.last_error}});
  }
  return {{"out", r.out},
          {"domain", r.domain},
          {"wall_s", r.wall_s},
          {"messages", r.messages},
          {"bytes", r.bytes},
          {"file_bytes", r.file_bytes},
          {"first_receive_ns", r.first_receive_ns},
          {"last_receive_ns", r.last_receive_ns},
          {"stopped", r.stopped},
          {"topics", topics}};
}

}  // namespace sensvla::dds
