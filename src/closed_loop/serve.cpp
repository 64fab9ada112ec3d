// The live node of `sensvla serve` (see serve.h).
#include "closed_loop/serve.h"

#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "closed_loop/chunk_source.h"
#include "closed_loop/fault_injector.h"
#include "closed_loop/metrics.h"
#include "closed_loop/stream_messages.h"
#include "core/error.h"
#include "data/live_recording.h"
#include "dds/runtime_topics.h"
#include "io/runtime_messages.h"
#include "runtime/clock.h"
#include "runtime/controller.h"

namespace sensvla::loop {
namespace {

constexpr int64_t kTickNs = 40'000'000;

// One received sample, as the control thread takes it from the inbox.
struct Inbound {
  int topic = 0;  // index into Node::topics_
  int64_t receive_ns = 0, source_ns = 0;
  Payload data;
};

// The inference request with what the control thread knew when it made it.
struct Request {
  uint64_t seq = 0;
  runtime::InferenceRequest request;
  int64_t newest_source_ns = 0;  // writer timestamp of the newest sensor message delivered before it
};

// The topics the node subscribes to: every sensor topic of the table (SPEC
// §2, both camera forms), calibration, the prompt; not the ground truth nor
// its own outputs.
std::vector<dds::TopicSpec> subscribed_topics(bool expert) {
  std::vector<dds::TopicSpec> out;
  for (const dds::TopicSpec& t : dds::known_topics()) {
    if (dds::is_node_output(t.topic) || t.topic.rfind("/ground_truth/", 0) == 0) continue;
    out.push_back(t);
  }
  if (expert) out.push_back(dds::topic_spec(kExpertCommandTopic, "sensvla_msgs/msg/LoaderCommand"));
  return out;
}

class Node {
 public:
  explicit Node(const ServeOptions& o);
  ServeReport run();

 private:
  std::unique_ptr<ChunkSource> make_source();
  runtime::ControllerConfig controller_config() const;
  void subscribe();
  void deliver();
  void tick(int64_t now_ns);
  void post_request(int64_t now_ns);
  void inference_loop();
  void note_status(const runtime::TickOutput& out, int64_t now_ns);
  void publish_final_stop(int64_t now_ns);
  void finish(ServeReport* r);

  const ServeOptions& o_;
  runtime::SystemClock clock_;
  std::mutex expert_mutex_;
  io::msg::LoaderCommand expert_command_;  // latest from kExpertCommandTopic (stand still before one)
  std::unique_ptr<ChunkSource> source_;
  runtime::Controller controller_;
  data::LiveRecording live_{"serve", ""};
  std::mutex live_mutex_;  // guards live_: control thread add/prune, inference prepare
  MessageSummarizer summarizer_;
  dds::Participant participant_;
  std::vector<dds::TopicSpec> topics_;
  std::vector<dds::Reader> readers_;
  dds::Writer command_writer_, status_writer_, path_writer_;
  std::mutex inbox_mutex_;
  std::vector<Inbound> inbox_, taken_;
  std::mutex request_mutex_;
  std::condition_variable request_cv_;
  Request request_;
  std::atomic<bool> quit_{false};
  // Control thread's bookkeeping.
  int64_t newest_source_ns_ = 0;
  std::map<int64_t, int64_t> source_by_obs_;  // obs stamp -> newest_source_ns (inference thread writes, under mutex)
  std::mutex source_mutex_;
  int64_t last_plan_obs_ = -1;
  runtime::Mode mode_ = runtime::Mode::Stopped;
  io::msg::LoaderCommand last_command_;
  io::msg::DiagnosticArray status_msg_;
  io::msg::Path path_msg_;
  ServeReport r_;
  std::vector<double> jitter_ms_, sensor_to_command_ms_;
  // Inference thread's.
  std::vector<double> compute_ms_, prepare_ms_;
  std::atomic<int64_t> chunks_{0}, failures_{0}, paths_{0};
};

Node::Node(const ServeOptions& o)
    : o_(o), source_(make_source()), controller_(controller_config()), participant_(o.participant) {
  r_.policy = o.policy;
  r_.domain = participant_.domain();
  topics_ = subscribed_topics(source_kind(o.policy) == SourceKind::Expert);
  command_writer_ = participant_.create_writer(dds::topic_spec("/vehicle/command"));
  status_writer_ = participant_.create_writer(dds::topic_spec("/runtime/status"));
  path_writer_ = participant_.create_writer(dds::topic_spec("/policy/path"));
}

std::unique_ptr<ChunkSource> Node::make_source() {
  switch (source_kind(o_.policy)) {
    case SourceKind::Expert:
      return make_expert_source([this] {
        std::lock_guard<std::mutex> lock(expert_mutex_);
        return expert_command_;
      });
    case SourceKind::Zero: return make_zero_source();
    case SourceKind::Model: break;
  }
  return make_model_source(o_.policy, o_.device);
}

runtime::ControllerConfig Node::controller_config() const {
  runtime::ControllerConfig c;
  c.executor.kind = o_.executor;
  c.executor.receding_steps = o_.receding_steps;
  c.watchdog.model_uses_lidar = source_->uses_lidar();
  c.watchdog.continue_without_camera = o_.continue_without_camera;
  return c;
}

// Reader callbacks only copy the sample into the inbox (Fast DDS's receive
// threads must not wait on the control thread's work).
void Node::subscribe() {
  for (size_t i = 0; i < topics_.size(); ++i) {
    const int index = static_cast<int>(i);
    if (topics_[i].topic == kExpertCommandTopic) {
      readers_.push_back(participant_.create_reader<io::msg::LoaderCommand>(
          topics_[i], [this](const io::msg::LoaderCommand& c, const dds::Sample&) {
            std::lock_guard<std::mutex> lock(expert_mutex_);
            expert_command_ = c;
          }));
      continue;
    }
    readers_.push_back(participant_.create_reader(topics_[i], [this, index](const dds::Sample& s) {
      auto data = std::make_shared<std::vector<uint8_t>>(s.data, s.data + s.size);
      std::lock_guard<std::mutex> lock(inbox_mutex_);
      inbox_.push_back({index, s.receive_ns, s.source_ns, std::move(data)});
    }));
  }
}

// The samples received since the last tick, in reception order: into the
// live recording (under its lock) and, for watched streams, the watchdog.
void Node::deliver() {
  taken_.clear();
  {
    std::lock_guard<std::mutex> lock(inbox_mutex_);
    taken_.swap(inbox_);
  }
  if (taken_.empty()) return;
  {
    std::lock_guard<std::mutex> lock(live_mutex_);
    for (const Inbound& m : taken_) live_.add(topics_[m.topic].topic, static_cast<uint64_t>(m.receive_ns), m.data);
  }
  for (const Inbound& m : taken_) {
    ++r_.messages;
    const std::string& topic = topics_[m.topic].topic;
    const auto stream = stream_of_topic(topic);
    if (!stream) continue;
    newest_source_ns_ = std::max(newest_source_ns_, m.source_ns);
    const bool raw = topics_[m.topic].type == "sensor_msgs/msg/Image";
    const SummaryResult s = summarizer_.summarize(*stream, m.data->data(), m.data->size(), raw);
    if (!s.decoded) ++r_.undecodable;
    controller_.on_message(s.summary);
  }
}

void Node::note_status(const runtime::TickOutput& out, int64_t now_ns) {
  if (out.publish_status) {
    dds::fill_status_message(controller_.status(), now_ns, &status_msg_);
    if (status_writer_.write_message(status_msg_)) ++r_.statuses_published;
  }
  if (!out.mode_changed && r_.ticks > 1) return;
  mode_ = out.mode;
  r_.transitions.push_back({now_ns * 1e-9, runtime::mode_name(out.mode)});
  if (!o_.on_status) return;
  const runtime::RuntimeStatus& s = controller_.status();
  nlohmann::json j{{"t", now_ns * 1e-9}, {"mode", runtime::mode_name(s.mode)}, {"level", s.level},
                   {"reason", s.reason}, {"deadline_misses", s.deadline_misses}, {"chunks", s.chunks}};
  o_.on_status(j.dump());
}

void Node::tick(int64_t now_ns) {
  deliver();
  const runtime::TickOutput out = controller_.tick(now_ns);
  ++r_.ticks;
  last_command_ = out.command;
  if (command_writer_.write_message(out.command)) ++r_.commands_published;
  note_status(out, now_ns);
  // The first command from a new chunk: how old the newest message it saw is.
  const runtime::Executor& ex = controller_.executor();
  if (out.from_plan && !ex.idle() && ex.plan_obs_ns() != last_plan_obs_) {
    last_plan_obs_ = ex.plan_obs_ns();
    std::lock_guard<std::mutex> lock(source_mutex_);
    const auto it = source_by_obs_.find(last_plan_obs_);
    if (it != source_by_obs_.end() && it->second > 0)
      sensor_to_command_ms_.push_back((clock_.now_ns() - it->second) * 1e-6);
  }
  if (r_.ticks % 25 == 0) {
    std::lock_guard<std::mutex> lock(live_mutex_);
    live_.prune(data::LiveRecording::horizon(source_->data_config(), now_ns));
  }
  post_request(now_ns);
}

// The request for this tick, if the inference thread is not reading the
// slot right now (try_lock: the tick never waits; the next tick posts again).
void Node::post_request(int64_t now_ns) {
  std::unique_lock<std::mutex> lock(request_mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;
  ++request_.seq;
  controller_.fill_request(now_ns, &request_.request);
  request_.newest_source_ns = newest_source_ns_;
  lock.unlock();
  request_cv_.notify_one();
}

void Node::inference_loop() {
  uint64_t done = 0;
  Request request;
  runtime::Chunk chunk;
  while (!quit_.load()) {
    {
      std::unique_lock<std::mutex> lock(request_mutex_);
      const auto deadline = runtime::Deadline::after(clock_, 100'000'000);
      if (!runtime::wait_until(clock_, request_cv_, lock, deadline, [&] { return request_.seq != done || quit_.load(); }))
        continue;
      if (quit_.load()) break;
      request = request_;
      done = request.seq;
    }
    std::string why;
    const auto c0 = std::chrono::steady_clock::now();
    bool ok;
    {
      std::lock_guard<std::mutex> lock(live_mutex_);
      ok = source_->prepare(request.request, live_, &why);
    }
    const auto c1 = std::chrono::steady_clock::now();
    ok = ok && source_->act(request.request, &chunk, &why);
    if (!ok) {
      ++failures_;
      continue;
    }
    compute_ms_.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - c0).count());
    prepare_ms_.push_back(std::chrono::duration<double, std::milli>(c1 - c0).count());
    chunk.obs_stamp_ns = request.request.obs_stamp_ns;
    chunk.arrival_ns = clock_.now_ns();
    {
      std::lock_guard<std::mutex> lock(source_mutex_);
      source_by_obs_[chunk.obs_stamp_ns] = request.newest_source_ns;
      while (source_by_obs_.size() > 64) source_by_obs_.erase(source_by_obs_.begin());
    }
    const runtime::ChunkStatus status = controller_.on_chunk(chunk);
    if (status != runtime::ChunkStatus::Accepted && status != runtime::ChunkStatus::Replaced) continue;
    ++chunks_;
    dds::fill_path_message(chunk, controller_.config().executor.step_ns(), &path_msg_);
    if (path_writer_.write_message(path_msg_)) ++paths_;
  }
}

// A stop command: standing still with the wheels where they are.
void Node::publish_final_stop(int64_t now_ns) {
  io::msg::LoaderCommand stop = last_command_;
  stop.header.stamp = {static_cast<int32_t>(now_ns / 1'000'000'000), static_cast<uint32_t>(now_ns % 1'000'000'000)};
  stop.vx = 0;
  stop.boom_rate = 0;
  stop.bucket_rate = 0;
  if (command_writer_.write_message(stop)) ++r_.commands_published;
  command_writer_.wait_for_acknowledgments(1'000'000'000);
  status_writer_.wait_for_acknowledgments(500'000'000);
}

ServeReport Node::run() {
  subscribe();
  std::thread inference([this] { inference_loop(); });
  const auto wall0 = std::chrono::steady_clock::now();
  const int64_t start = clock_.now_ns();
  int64_t next = start;
  const bool limited = o_.duration_s > 0;
  const int64_t end = start + static_cast<int64_t>(o_.duration_s * 1e9);
  while (!(o_.stop && o_.stop->load()) && !(limited && next >= end)) {
    int64_t now = clock_.now_ns();
    if (next > now) {
      // Sleep in slices of <= 50 ms so a stop is seen promptly.
      std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<int64_t>(next - now, 50'000'000)));
      continue;
    }
    const double late_ms = (now - next) * 1e-6;
    jitter_ms_.push_back(late_ms);
    if (late_ms > kTickNs * 1e-6) ++r_.late_ticks;
    tick(now);
    next += kTickNs;
    if (next <= clock_.now_ns()) next += ((clock_.now_ns() - next) / kTickNs + 1) * kTickNs;  // skip missed ticks
  }
  quit_.store(true);
  request_cv_.notify_one();
  inference.join();
  publish_final_stop(clock_.now_ns());
  r_.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  finish(&r_);
  return std::move(r_);
}

void Node::finish(ServeReport* r) {
  const runtime::RuntimeStatus& s = controller_.status();
  r->deadline_misses = s.deadline_misses;
  r->chunks = chunks_.load();
  r->compute_failures = failures_.load();
  r->paths_published = paths_.load();
  r->jitter_p50_ms = quantile(jitter_ms_, 0.5);
  r->jitter_p99_ms = quantile(jitter_ms_, 0.99);
  r->jitter_max_ms = quantile(jitter_ms_, 1.0);
  r->compute_p50_ms = quantile(compute_ms_, 0.5);
  r->compute_p99_ms = quantile(compute_ms_, 0.99);
  r->prepare_p50_ms = quantile(prepare_ms_, 0.5);
  r->prepare_p99_ms = quantile(prepare_ms_, 0.99);
  r->sensor_to_command_p50_ms = quantile(sensor_to_command_ms_, 0.5);
  r->sensor_to_command_p99_ms = quantile(sensor_to_command_ms_, 0.99);
  for (size_t i = 0; i < readers_.size(); ++i) {
    const dds::ReaderStats st = readers_[i].stats();
    r->malformed += static_cast<int64_t>(st.malformed + st.oversize);
    r->readers[topics_[i].topic] = st;
  }
}

}  // namespace

ServeReport serve(const ServeOptions& options) {
  if (options.policy.empty()) throw_bad_input("serve: give --checkpoint DIR or --policy expert|zero");
  if (options.receding_steps < 1) throw_bad_input("serve: --receding-steps must be >= 1");
  if (options.duration_s < 0) throw_bad_input("serve: --duration must be >= 0");
  Node node(options);
  return node.run();
}

std::string to_json(const ServeReport& r) {
  nlohmann::json readers = nlohmann::json::object();
  for (const auto& [topic, s] : r.readers)
    readers[topic] = {{"accepted", s.accepted}, {"malformed", s.malformed}, {"oversize", s.oversize}, {"lost", s.lost},
                      {"last_error", s.last_error}};
  nlohmann::json transitions = nlohmann::json::array();
  for (const auto& [t, mode] : r.transitions) transitions.push_back({{"t", t}, {"mode", mode}});
  nlohmann::json j{{"policy", r.policy}, {"domain", r.domain}, {"wall_s", r.wall_s}, {"ticks", r.ticks},
                   {"commands_published", r.commands_published}, {"statuses_published", r.statuses_published},
                   {"paths_published", r.paths_published}, {"late_ticks", r.late_ticks},
                   {"deadline_misses", r.deadline_misses}, {"chunks", r.chunks},
                   {"compute_failures", r.compute_failures}, {"messages", r.messages}, {"malformed", r.malformed},
                   {"undecodable", r.undecodable},
                   {"tick_jitter_ms", {{"p50", r.jitter_p50_ms}, {"p99", r.jitter_p99_ms}, {"max", r.jitter_max_ms}}},
                   {"compute_ms", {{"p50", r.compute_p50_ms}, {"p99", r.compute_p99_ms}}},
                   {"prepare_ms", {{"p50", r.prepare_p50_ms}, {"p99", r.prepare_p99_ms}}},
                   {"sensor_to_command_ms", {{"p50", r.sensor_to_command_p50_ms}, {"p99", r.sensor_to_command_p99_ms}}},
                   {"transitions", transitions}, {"readers", readers}};
  return j.dump(2);
}

}  // namespace sensvla::loop
