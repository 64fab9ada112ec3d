// `bridge --simulate` (see sim_bridge.h).
#include "closed_loop/sim_bridge.h"

#include <chrono>
#include <map>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "closed_loop/episode.h"
#include "closed_loop/metrics.h"
#include "closed_loop/serve.h"
#include "core/error.h"
#include "dds/payload.h"
#include "runtime/clock.h"
#include "sim/recorder.h"
#include "sim/session.h"

namespace sensvla::loop {
namespace {

using SteadyTime = std::chrono::steady_clock::time_point;

// Sleeps until `until` in slices of <= 50 ms; false when stopped first.
bool sleep_until(SteadyTime until, const std::atomic<bool>* stop) {
  for (;;) {
    if (stop && stop->load()) return false;
    const auto now = std::chrono::steady_clock::now();
    if (now >= until) return true;
    std::this_thread::sleep_for(std::min<std::chrono::nanoseconds>(until - now, std::chrono::milliseconds(50)));
  }
}

io::msg::Time ros_time(int64_t ns) {
  return {static_cast<int32_t>(ns / 1'000'000'000), static_cast<uint32_t>(ns % 1'000'000'000)};
}

class SimBridge {
 public:
  explicit SimBridge(const SimBridgeOptions& o);
  SimBridgeReport run();

 private:
  io::msg::LoaderCommand choose_command();
  void publish_messages(int64_t now_ns);
  void publish_ground_truth();
  void finish();
  SteadyTime wall_of(int64_t sim_ns) const {
    return wall0_ + std::chrono::nanoseconds(sim_ns - static_cast<int64_t>(session_.start_ns()));
  }

  const SimBridgeOptions& o_;
  sim::Session session_;
  FaultInjector injector_;
  dds::Participant participant_;
  std::map<std::string, dds::Writer> writers_;
  dds::Writer expert_writer_, events_writer_;
  dds::Reader command_reader_;
  std::mutex command_mutex_;
  io::msg::LoaderCommand command_;
  int64_t command_receive_ns_ = -1;
  std::atomic<int64_t> commands_{0};
  runtime::SystemClock ros_clock_;
  SteadyTime wall0_;
  int64_t ros_offset_ns_ = 0;  // ROS time − simulated time
  std::vector<sim::SimMessage> taken_;
  std::vector<WireMessage> released_;
  std::vector<double> lateness_ms_;
  size_t events_sent_ = 0;
  SimBridgeReport r_;
};

DriveOptions drive_options(const SimBridgeOptions& o) {
  if (o.scenario != "loading" && o.scenario != "driving")
    throw_bad_input("bridge --simulate: --scenario must be loading or driving, got '" + o.scenario + "'");
  if (!(o.duration_s > 0)) throw_bad_input("bridge --simulate: --duration must be > 0");
  DriveOptions d;
  d.scenario = o.scenario;
  d.preset = o.preset;
  d.seed = o.seed;
  d.duration_s = o.duration_s;
  d.faults = o.faults;
  return d;
}

SimBridge::SimBridge(const SimBridgeOptions& o)
    : o_(o),
      session_(sim_options(drive_options(o), 0), 0, sim::SessionOptions{"", true}),
      injector_(runtime::FaultPlan::parse(o.faults), static_cast<int64_t>(session_.start_ns())),
      participant_(o.participant) {
  for (int t = 0; t < sim::kTopicCount; ++t) {
    if (t == sim::kCommand || t == sim::kBev) continue;
    writers_.emplace(sim::topic_name(t), participant_.create_writer(dds::topic_spec(sim::topic_name(t))));
  }
  expert_writer_ = participant_.create_writer(dds::topic_spec(kExpertCommandTopic, "sensvla_msgs/msg/LoaderCommand"));
  events_writer_ = participant_.create_writer(dds::topic_spec("/ground_truth/events"));
  command_reader_ = participant_.create_reader<io::msg::LoaderCommand>(
      dds::topic_spec("/vehicle/command"), [this](const io::msg::LoaderCommand& c, const dds::Sample& s) {
        std::lock_guard<std::mutex> lock(command_mutex_);
        command_ = c;
        command_receive_ns_ = s.receive_ns;
        ++commands_;
      });
  r_.scenario = o.scenario;
  r_.seed = o.seed;
  r_.domain = participant_.domain();
}

// The newest command if fresh, else hold still (see sim_bridge.h).
io::msg::LoaderCommand SimBridge::choose_command() {
  ++r_.ticks;
  {
    std::lock_guard<std::mutex> lock(command_mutex_);
    const int64_t age = ros_clock_.now_ns() - command_receive_ns_;
    if (command_receive_ns_ >= 0 && age <= static_cast<int64_t>(o_.command_timeout_s * 1e9)) {
      ++r_.ticks_followed;
      return command_;
    }
  }
  ++r_.ticks_held;
  io::msg::LoaderCommand hold;
  hold.articulation = session_.machine().state().articulation;
  return hold;
}

// The sensor messages of the last step, faulted, each at its arrival time.
void SimBridge::publish_messages(int64_t now_ns) {
  taken_.clear();
  session_.take_messages(&taken_);
  for (const sim::SimMessage& m : taken_) {
    if (m.topic == sim::kCommand || m.topic == sim::kBev || m.topic >= sim::kTopicCount) continue;
    injector_.push({sim::topic_name(m.topic), static_cast<int64_t>(m.stamp_ns), static_cast<int64_t>(m.log_ns), m.data});
  }
  released_.clear();
  injector_.release(now_ns, &released_);
  for (const WireMessage& m : released_) {
    if (!sleep_until(wall_of(m.arrival_ns), o_.stop)) return;
    const int topic = [&] {
      for (int t = 0; t < sim::kTopicCount; ++t)
        if (m.topic == sim::topic_name(t)) return t;
      return -1;
    }();
    std::vector<uint8_t> bytes = *m.data;
    if (topic >= 0 && dds::starts_with_header(sim::topic_type(topic)))
      dds::add_to_header_stamp(bytes.data(), bytes.size(), ros_offset_ns_);
    lateness_ms_.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() -
                                                                      wall_of(m.arrival_ns)).count());
    if (writers_.at(m.topic).write(bytes)) {
      ++r_.messages;
      r_.bytes += static_cast<int64_t>(bytes.size());
    } else {
      ++r_.write_failures;
    }
  }
}

void SimBridge::publish_ground_truth() {
  io::msg::LoaderCommand expert = session_.expert_command();
  expert.header.stamp = ros_time(ros_clock_.now_ns());
  (void)expert_writer_.write_message(expert);
  const auto& events = session_.events();
  for (; events_sent_ < events.size(); ++events_sent_) {
    (void)events_writer_.write_message(io::msg::String{events[events_sent_].json});
    r_.events.push_back(events[events_sent_].json);
  }
}

SimBridgeReport SimBridge::run() {
  if (o_.wait_for_node_s > 0) {
    r_.node_found = command_reader_.wait_for_writers(1, static_cast<int64_t>(o_.wait_for_node_s * 1e9));
    // A best-effort reader drops samples of writers it does not know yet (docs/dds.md, "Matching grace").
    if (r_.node_found) std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  wall0_ = std::chrono::steady_clock::now();
  ros_offset_ns_ = ros_clock_.now_ns() - static_cast<int64_t>(session_.start_ns());
  while (!session_.done() && !(o_.stop && o_.stop->load())) {
    const io::msg::LoaderCommand command = choose_command();
    session_.step(&command);
    publish_ground_truth();
    publish_messages(static_cast<int64_t>(session_.now_ns()));
    if (!sleep_until(wall_of(static_cast<int64_t>(session_.now_ns())), o_.stop)) break;
  }
  r_.stopped = o_.stop && o_.stop->load();
  r_.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
  finish();
  return std::move(r_);
}

void SimBridge::finish() {
  r_.sim_s = session_.time_s();
  std::vector<EventMark> marks;
  for (const auto& e : session_.events()) {
    marks.push_back(mark_of(e));
    r_.dumps += e.kind == "dump";
    r_.tunnel_exit |= e.kind == "tunnel_exit";
  }
  session_.finish();
  r_.cycles = static_cast<int>(completed_cycles(marks).size());
  r_.collisions = session_.collisions();
  r_.dumped_m3 = session_.machine().state().dumped_on_target;
  r_.tunnel_progress_m = session_.tunnel_progress_m();
  r_.commands_received = commands_.load();
  r_.lateness_p50_ms = quantile(lateness_ms_, 0.5);
  r_.lateness_p99_ms = quantile(lateness_ms_, 0.99);
  r_.faults = injector_.counters();
  for (auto& [topic, w] : writers_) w.wait_for_acknowledgments(1'000'000'000);
  events_writer_.wait_for_acknowledgments(500'000'000);
  // Best-effort samples are never acknowledged: linger so readers take the last ones.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
}

}  // namespace

SimBridgeReport run_sim_bridge(const SimBridgeOptions& options) {
  SimBridge bridge(options);
  return bridge.run();
}

std::string to_json(const SimBridgeReport& r) {
  nlohmann::json j{{"scenario", r.scenario}, {"seed", r.seed}, {"domain", r.domain}, {"sim_s", r.sim_s},
                   {"wall_s", r.wall_s}, {"stopped", r.stopped}, {"node_found", r.node_found}, {"cycles", r.cycles},
                   {"dumps", r.dumps}, {"collisions", r.collisions}, {"dumped_m3", r.dumped_m3},
                   {"tunnel_progress_m", r.tunnel_progress_m}, {"tunnel_exit", r.tunnel_exit},
                   {"commands_received", r.commands_received}, {"ticks", r.ticks},
                   {"ticks_followed", r.ticks_followed}, {"ticks_held", r.ticks_held}, {"messages", r.messages},
                   {"bytes", r.bytes}, {"write_failures", r.write_failures},
                   {"lateness_ms", {{"p50", r.lateness_p50_ms}, {"p99", r.lateness_p99_ms}}},
                   {"faults_injected",
                    {{"dropped", r.faults.dropped}, {"frozen", r.faults.frozen}, {"black", r.faults.blackened},
                     {"sparse", r.faults.sparsified}, {"nan", r.faults.poisoned}, {"delayed", r.faults.delayed}}},
                   {"events", r.events}};
  return j.dump(2);
}

}  // namespace sensvla::loop
