// Recording → wire with the recording's timing (player.h).
#include "dds/player.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <map>
#include <thread>

#include "core/error.h"
#include "core/log.h"
#include "dds/payload.h"
#include "io/mcap_reader.h"

namespace sensvla::dds {

namespace {

using Steady = std::chrono::steady_clock;

// See wait_for_subscribers() and finish().
constexpr int kMatchGraceMs = 250;
constexpr int kLingerMs = 300;

std::string format_number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

int64_t system_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

struct Channel {
  size_t topic_index = 0;
  Writer writer;
  std::unique_ptr<PayloadCheck> check;
  bool restamp = false;
};

// Nearest-rank quantile.
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t rank = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
  const size_t k = std::min(v.size() - 1, rank > 0 ? rank - 1 : 0);
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

class Player {
 public:
  explicit Player(const PlayerOptions& o) : o_(o) {
    if (!(o.rate >= 0) || !std::isfinite(o.rate)) throw_bad_input("--rate " + format_number(o.rate) + ": expected >= 0 (0: as fast as possible)");
    if (o.restamp && o.rate == 0) throw_bad_input("--restamp needs a rate > 0: stamps follow the paced wall clock");
    if (!(o.duration_s >= 0)) throw_bad_input("--duration " + format_number(o.duration_s) + ": expected >= 0");
    reader_ = io::McapReader::open(o.mcap);
    report_.mcap = o.mcap;
    report_.rate = o.rate;
  }

  PlayerReport run() {
    select_channels();
    participant_ = std::make_unique<Participant>(o_.participant);
    report_.domain = participant_->domain();
    for (auto& [id, ch] : channels_) ch.writer = participant_->create_writer(topic_spec_of(ch));
    wait_for_subscribers();
    start_steady_ = Steady::now();
    start_system_ns_ = system_now_ns();
    last_progress_ = start_steady_;
    io::ReadOptions ro;
    for (const auto& [id, ch] : channels_) ro.topics.push_back(report_.topics[ch.topic_index].topic);
    while (!done_) {
      ++report_.loops;
      const size_t n = reader_->read_messages(ro, [&](const io::MessageView& m) { on_message(m); });
      if (n == 0 || !o_.loop) break;
      ++loop_;
    }
    finish();
    return report_;
  }

 private:
  void select_channels() {
    std::map<std::string, const io::Channel*> by_topic;
    for (const auto& [id, c] : reader_->channels()) by_topic[c.topic] = &c;
    std::vector<std::string> topics = o_.topics;
    if (topics.empty()) {
      for (const auto& [topic, c] : by_topic) {
        if (c->message_encoding == "cdr" && !is_node_output(topic)) topics.push_back(topic);
      }
    }
    for (const auto& topic : topics) {
      auto it = by_topic.find(topic);
      if (it == by_topic.end()) throw_bad_input(o_.mcap + ": no channel on topic " + topic);
      const io::Channel& c = *it->second;
      auto schema = reader_->schemas().find(c.schema_id);
      if (c.message_encoding != "cdr" || schema == reader_->schemas().end()) {
        throw_bad_input(o_.mcap + ": topic " + topic + " is not a ROS 2 CDR channel (encoding '" + c.message_encoding + "')");
      }
      TopicSpec spec;
      try {
        spec = topic_spec(topic, schema->second.name);
      } catch (const Error& e) {
        throw_bad_input(o_.mcap + ": " + e.what());
      }
      Channel ch;
      ch.topic_index = report_.topics.size();
      ch.check = make_payload_check(spec.type);
      ch.restamp = o_.restamp && starts_with_header(spec.type);
      report_.topics.push_back({spec.topic, spec.type, spec.qos});
      channels_.emplace(c.id, std::move(ch));
    }
    if (channels_.empty()) throw_bad_input(o_.mcap + ": no ROS 2 CDR topic to publish");
    loop_span_ns_ = loop_span();
  }

  TopicSpec topic_spec_of(const Channel& ch) const {
    const PlayerTopic& t = report_.topics[ch.topic_index];
    return {t.topic, t.type, t.qos};
  }

  // Sets the time origin (the first log time) and returns the loop span:
  // the recording's span plus the shortest mean message interval of its
  // topics. From the summary's statistics when the file has them (the
  // busiest channel's count over the whole span), else one pass over the
  // selected messages' log times.
  int64_t loop_span() {
    uint64_t first = UINT64_MAX, end = 0, busiest = 0;
    if (const auto& st = reader_->statistics(); st && st->message_count > 0) {
      first = st->message_start_time;
      end = st->message_end_time;
      for (const auto& [id, ch] : channels_) {
        auto c = st->channel_message_counts.find(id);
        if (c != st->channel_message_counts.end()) busiest = std::max(busiest, c->second);
      }
    } else {
      std::map<uint16_t, uint64_t> counts;
      io::ReadOptions ro;
      for (const auto& [id, ch] : channels_) ro.topics.push_back(report_.topics[ch.topic_index].topic);
      reader_->read_messages(ro, [&](const io::MessageView& m) {
        busiest = std::max(busiest, ++counts[m.channel->id]);
        first = std::min(first, m.log_time);
        end = std::max(end, m.log_time);
      });
    }
    if (first == UINT64_MAX) return 0;
    first_log_ns_ = first;
    // 1 ms between passes of a file with at most one message per topic.
    const uint64_t gap = busiest >= 2 && end > first ? (end - first) / (busiest - 1) : 1'000'000;
    return static_cast<int64_t>(end - first + gap);
  }

  void wait_for_subscribers() {
    if (o_.wait_for_subscribers <= 0) return;
    const auto until = Steady::now() + std::chrono::duration<double>(o_.wait_timeout_s);
    for (auto& [id, ch] : channels_) {
      const int64_t left = std::chrono::duration_cast<std::chrono::nanoseconds>(until - Steady::now()).count();
      if (!ch.writer.wait_for_readers(o_.wait_for_subscribers, std::max<int64_t>(left, 0))) {
        throw_internal("bridge: " + std::to_string(ch.writer.matched_readers()) + " subscriber(s) on " +
                       ch.writer.spec().topic + " after " + format_number(o_.wait_timeout_s) + " s, waited for " +
                       std::to_string(o_.wait_for_subscribers));
      }
    }
    // A writer matches a reader when it learns of it; the reader matches the
    // writer when it learns of the writer, and a best-effort reader drops
    // samples of writers it does not know yet. Discovery runs both ways at
    // once, so a moment's grace covers the other direction.
    std::this_thread::sleep_for(std::chrono::milliseconds(kMatchGraceMs));
  }

  bool stop_requested() const { return o_.stop != nullptr && o_.stop->load(std::memory_order_relaxed); }

  // Sleeps until `due`, in slices so that a stop request or the end of the
  // duration ends the wait; false when playing must end instead.
  bool wait_until(Steady::time_point due) {
    for (;;) {
      if (stop_requested()) {
        report_.stopped = true;
        return false;
      }
      const auto now = Steady::now();
      if (o_.duration_s > 0 && now - start_steady_ >= std::chrono::duration<double>(o_.duration_s)) return false;
      if (now >= due) return true;
      std::this_thread::sleep_for(std::min<Steady::duration>(due - now, std::chrono::milliseconds(50)));
    }
  }

  void on_message(const io::MessageView& m) {
    if (done_) return;
    auto it = channels_.find(m.channel->id);
    if (it == channels_.end()) return;
    Channel& ch = it->second;
    PlayerTopic& t = report_.topics[ch.topic_index];
    const int64_t offset_ns = static_cast<int64_t>(m.log_time - first_log_ns_) + loop_ * loop_span_ns_;
    report_.recording_s = std::max(report_.recording_s, offset_ns * 1e-9);
    const auto due = o_.rate > 0 ? start_steady_ + std::chrono::nanoseconds(static_cast<int64_t>(offset_ns / o_.rate))
                                 : Steady::now();
    if (!wait_until(due)) {
      done_ = true;
      return;
    }
    try {
      ch.check->check(m.data, m.size);
    } catch (const Error& e) {
      ++t.malformed;
      ++report_.malformed;
      SENSVLA_LOG(Warn) << "bridge: skipping a malformed message on " << t.topic << ": " << e.what();
      return;
    }
    const uint8_t* data = m.data;
    if (ch.restamp) {
      scratch_.assign(m.data, m.data + m.size);
      const int64_t stamp = header_stamp_ns(scratch_.data(), scratch_.size());
      const int64_t want = start_system_ns_ +
                           static_cast<int64_t>((stamp - static_cast<int64_t>(first_log_ns_) + loop_ * loop_span_ns_) / o_.rate);
      add_to_header_stamp(scratch_.data(), scratch_.size(), want - stamp);
      data = scratch_.data();
    }
    if (!ch.writer.write(data, m.size)) {
      ++t.write_failures;
      ++report_.write_failures;
      return;
    }
    const auto written = Steady::now();
    if (o_.rate > 0) lateness_ms_.push_back(std::chrono::duration<double, std::milli>(written - due).count());
    last_write_ = written;
    ++t.messages;
    t.bytes += m.size;
    ++report_.messages;
    report_.bytes += m.size;
    if (o_.on_progress && written - last_progress_ >= std::chrono::seconds(1)) {
      last_progress_ = written;
      update_summary();
      o_.on_progress(report_);
    }
  }

  void update_summary() {
    report_.wall_s = report_.messages ? std::chrono::duration<double>(last_write_ - start_steady_).count() : 0;
    const double rec = report_.recording_s;
    report_.recording_bytes_per_s = rec > 0 ? report_.bytes / rec : 0;
    report_.recording_messages_per_s = rec > 0 ? report_.messages / rec : 0;
  }

  void finish() {
    // Samples still in flight (reliable ones not yet acknowledged,
    // best-effort ones still in Fast DDS's send queue) leave before the
    // writers go.
    for (auto& [id, ch] : channels_) (void)ch.writer.wait_for_acknowledgments(1'000'000'000);
    // Best-effort samples are never acknowledged, and a reader that learns
    // of the writers' removal (discovery traffic, on another socket and
    // thread) before it has processed their last samples drops those: the
    // last message of a file was lost this way on a loaded machine. A
    // moment's linger lets the data go first.
    if (report_.messages > 0) std::this_thread::sleep_for(std::chrono::milliseconds(kLingerMs));
    for (auto& [id, ch] : channels_) report_.topics[ch.topic_index].matched_readers = ch.writer.matched_readers();
    if (stop_requested()) report_.stopped = true;
    update_summary();
    report_.lateness_p50_ms = quantile(lateness_ms_, 0.5);
    report_.lateness_p99_ms = quantile(lateness_ms_, 0.99);
    report_.lateness_max_ms = lateness_ms_.empty() ? 0 : *std::max_element(lateness_ms_.begin(), lateness_ms_.end());
    if (o_.on_progress) o_.on_progress(report_);
  }

  PlayerOptions o_;
  std::unique_ptr<io::McapReader> reader_;
  std::unique_ptr<Participant> participant_;
  std::map<uint16_t, Channel> channels_;  // by MCAP channel id
  PlayerReport report_;
  uint64_t first_log_ns_ = 0;
  int64_t loop_span_ns_ = 0;
  int64_t loop_ = 0;
  bool done_ = false;
  Steady::time_point start_steady_, last_write_, last_progress_;
  int64_t start_system_ns_ = 0;
  std::vector<uint8_t> scratch_;
  std::vector<double> lateness_ms_;
};

}  // namespace

PlayerReport play_recording(const PlayerOptions& options) { return Player(options).run(); }

nlohmann::json to_json(const PlayerReport& r) {
  nlohmann::json topics = nlohmann::json::array();
  for (const auto& t : r.topics) {
    topics.push_back({{"topic", t.topic},
                      {"type", t.type},
                      {"qos", to_string(t.qos)},
                      {"messages", t.messages},
                      {"bytes", t.bytes},
                      {"malformed", t.malformed},
                      {"write_failures", t.write_failures},
                      {"matched_readers", t.matched_readers}});
  }
  return {{"mcap", r.mcap},
          {"domain", r.domain},
          {"rate", r.rate},
          {"loops", r.loops},
          {"messages", r.messages},
          {"bytes", r.bytes},
          {"malformed", r.malformed},
          {"write_failures", r.write_failures},
          {"wall_s", r.wall_s},
          {"recording_s", r.recording_s},
          {"realtime_factor", r.realtime_factor()},
          {"messages_per_s", r.messages_per_s()},
          {"mb_per_s", r.bytes_per_s() / 1e6},
          {"recording_messages_per_s", r.recording_messages_per_s},
          {"recording_mb_per_s", r.recording_bytes_per_s / 1e6},
          {"lateness_ms", {{"p50", r.lateness_p50_ms}, {"p99", r.lateness_p99_ms}, {"max", r.lateness_max_ms}}},
          {"stopped", r.stopped},
          {"topics", topics}};
}

}  // namespace sensvla::dds
