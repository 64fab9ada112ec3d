// The in-memory, growing recording and its payload store (see live_recording.h).
#include "data/live_recording.h"

#include <algorithm>
#include <numeric>
#include <unordered_map>

#include "data/sync.h"

namespace sensvla::data {

struct LiveRecording::Store {
  struct Held {
    std::string topic;
    uint64_t log_time = 0;
    Payload bytes;
  };
  std::string path;
  std::unordered_map<uint32_t, Held> by_sequence;
  size_t bytes = 0;

  void erase(const MessageRef& ref) {
    auto it = by_sequence.find(ref.sequence);
    if (it == by_sequence.end() || it->second.log_time != ref.log_time) return;
    bytes -= it->second.bytes->size();
    by_sequence.erase(it);
  }
};

namespace {

// The store as SampleAssembler sees it: the wanted messages in log-time
// order, ties in arrival order, as a file's log-time read delivers them.
class StoreSource : public MessageSource {
 public:
  explicit StoreSource(std::shared_ptr<const LiveRecording::Store> store) : store_(std::move(store)) {}

  size_t fetch(const std::vector<WantedMessage>& wanted, const Found& found) override {
    order_.resize(wanted.size());
    std::iota(order_.begin(), order_.end(), size_t{0});
    std::sort(order_.begin(), order_.end(), [&](size_t a, size_t b) {
      const MessageRef &x = wanted[a].ref, &y = wanted[b].ref;
      return x.log_time != y.log_time ? x.log_time < y.log_time : x.sequence < y.sequence;
    });
    size_t count = 0;
    for (size_t i : order_) {
      const WantedMessage& w = wanted[i];
      auto it = store_->by_sequence.find(w.ref.sequence);
      if (it == store_->by_sequence.end() || it->second.log_time != w.ref.log_time || it->second.topic != w.topic)
        continue;
      ++count;
      const auto& bytes = *it->second.bytes;
      found(i, bytes.data(), bytes.size(),
            store_->path + ": " + w.topic + " message logged at " + std::to_string(w.ref.log_time));
    }
    return count;
  }

 private:
  std::shared_ptr<const LiveRecording::Store> store_;
  std::vector<size_t> order_;
};

// Index of the first entry to keep: the newest one older than `older_than`
// stays (see the pruning rule).
size_t first_kept(const std::vector<int64_t>& stamps, int64_t older_than) {
  const size_t newer = static_cast<size_t>(std::lower_bound(stamps.begin(), stamps.end(), older_than) - stamps.begin());
  return newer == 0 ? 0 : newer - 1;
}

template <class T>
void drop_front(Series<T>& s, size_t n) {
  s.stamps.erase(s.stamps.begin(), s.stamps.begin() + static_cast<std::ptrdiff_t>(n));
  s.values.erase(s.values.begin(), s.values.begin() + static_cast<std::ptrdiff_t>(n));
}

template <class T>
void prune_series(Series<T>& s, int64_t older_than) {
  drop_front(s, first_kept(s.stamps, older_than));
}

}  // namespace

LiveRecording::LiveRecording(std::string name, std::string task_group)
    : recording_(std::make_shared<Recording>()), builder_(recording_.get()), store_(std::make_shared<Store>()) {
  recording_->path = "live:" + name;
  recording_->name = std::move(name);
  recording_->task_group = std::move(task_group);
  store_->path = recording_->path;
}

LiveRecording::~LiveRecording() = default;

void LiveRecording::add(const std::string& topic, uint64_t log_time, Payload payload) {
  if (!payload) payload = std::make_shared<const std::vector<uint8_t>>();
  const uint32_t sequence = next_sequence_++;
  const RecordingBuilder::Added added = builder_.add(topic, log_time, sequence, payload->data(), payload->size());
  if (!added.heavy) return;
  store_->bytes += payload->size();
  store_->by_sequence[sequence] = {topic, log_time, std::move(payload)};
}

void LiveRecording::add(const std::string& topic, uint64_t log_time, const uint8_t* data, size_t size) {
  const uint32_t sequence = next_sequence_++;
  const RecordingBuilder::Added added = builder_.add(topic, log_time, sequence, data, size);
  if (!added.heavy) return;
  store_->bytes += size;
  store_->by_sequence[sequence] = {topic, log_time, std::make_shared<const std::vector<uint8_t>>(data, data + size)};
}

int64_t LiveRecording::horizon(const DataConfig& c, int64_t t0) {
  const int64_t dt = tick_ns(c);
  return t0 - int64_t{c.history_length} * c.history_stride * dt - seconds_ns(c.lidar_window_s) -
         seconds_ns(c.sensor_tolerance_s) - dt;
}

void LiveRecording::prune(int64_t older_than) {
  Recording& r = *recording_;
  prune_series(r.command, older_than);
  prune_series(r.odom, older_than);
  prune_series(r.joints, older_than);
  prune_series(r.prompt, older_than);
  for (auto& s : r.imu) prune_series(s, older_than);
  auto prune_heavy = [&](Series<MessageRef>& s) {
    const size_t n = first_kept(s.stamps, older_than);
    for (size_t k = 0; k < n; ++k) store_->erase(s.values[k]);
    drop_front(s, n);
  };
  for (auto& s : r.camera) prune_heavy(s);
  for (auto& s : r.lidar) prune_heavy(s);
  auto old = [&](const BackwardsStep& b) { return std::max(b.previous_ns, b.stamp_ns) < older_than; };
  r.backwards.erase(std::remove_if(r.backwards.begin(), r.backwards.end(), old), r.backwards.end());
}

std::unique_ptr<MessageSource> LiveRecording::message_source() const { return std::make_unique<StoreSource>(store_); }

size_t LiveRecording::payload_count() const { return store_->by_sequence.size(); }
size_t LiveRecording::payload_bytes() const { return store_->bytes; }

std::vector<std::string> LiveRecording::take_problems() {
  std::vector<std::string> out;
  out.swap(recording_->problems);
  return out;
}

}  // namespace sensvla::data
