// One closed-loop episode (see episode.h).
#include "closed_loop/episode.h"

#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>

#include <nlohmann/json.hpp>

#include "closed_loop/chunk_source.h"
#include "closed_loop/stream_messages.h"
#include "core/error.h"
#include "core/format.h"
#include "data/live_recording.h"
#include "dds/runtime_topics.h"
#include "io/mcap_writer.h"
#include "io/ros_messages.h"
#include "io/runtime_messages.h"
#include "runtime/controller.h"
#include "sim/presets.h"
#include "sim/recorder.h"
#include "sim/session.h"
#include "sim/simulator.h"

namespace sensvla::loop {

LatencyModel LatencyModel::parse(const std::string& spec, const std::string& where) {
  LatencyModel m;
  if (spec == "measured") {
    m.measured = true;
    return m;
  }
  const std::string prefix = "fixed:";
  if (spec.rfind(prefix, 0) == 0) {
    const std::string ms = spec.substr(prefix.size());
    char* end = nullptr;
    const double v = std::strtod(ms.c_str(), &end);
    if (!ms.empty() && end && *end == '\0' && v > 0 && v <= 10000) {
      m.fixed_ms = v;
      return m;
    }
  }
  throw_bad_input(where + ": expected fixed:MS (0 < MS <= 10000) or measured, got '" + spec + "'");
}

std::string episode_stem(int episode) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "episode_%03d", episode);
  return buf;
}

std::string LatencyModel::name() const { return measured ? "measured" : "fixed:" + format_number("%g", fixed_ms); }

namespace {

constexpr int64_t kTickNs = 40'000'000;

// CPU time of the calling thread: stage costs that hold on a loaded machine.
double thread_cpu_s() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// An MCAP of what the runtime saw and did, channels added as topics appear.
class EpisodeLog {
 public:
  explicit EpisodeLog(const std::string& path) {
    if (path.empty()) return;
    io::WriterOptions w;
    w.zstd_level = -3;
    writer_ = std::make_unique<io::McapWriter>(path, w);
    for (int t = 0; t < sim::kTopicCount; ++t) types_[sim::topic_name(t)] = sim::topic_type(t);
    types_["/runtime/status"] = "diagnostic_msgs/msg/DiagnosticArray";
    types_["/policy/path"] = "nav_msgs/msg/Path";
    types_["/ground_truth/events"] = "std_msgs/msg/String";
  }
  void write(const std::string& topic, int64_t log_ns, const std::vector<uint8_t>& data) {
    if (!writer_) return;
    auto it = channels_.find(topic);
    if (it == channels_.end()) it = channels_.emplace(topic, io::add_ros2_channel(*writer_, topic, types_.at(topic))).first;
    writer_->write_message(it->second, static_cast<uint64_t>(log_ns), static_cast<uint64_t>(log_ns), data.data(), data.size());
  }
  void close(const std::map<std::string, std::string>& meta) {
    if (!writer_) return;
    io::Metadata m;
    m.name = "sensvla";
    m.metadata = {meta.begin(), meta.end()};
    writer_->write_metadata(m);
    writer_->close();
  }

 private:
  std::unique_ptr<io::McapWriter> writer_;
  std::map<std::string, std::string> types_;
  std::map<std::string, uint16_t> channels_;
};

}  // namespace

sim::SimOptions sim_options(const DriveOptions& o, int episode) {
  sim::SimOptions s;
  s.preset = sim::preset_by_name(o.preset);
  s.scenario = o.scenario;
  s.duration_s = o.duration_s;
  s.seed = o.seed + static_cast<uint64_t>(episode);
  // The episode's faults are the --faults spec alone: no random outages or
  // missing calibration from the dataset generator.
  s.faults = false;
  s.write_bev = false;
  // A tunnel the scripted operator drives in about 40 % of the episode
  // (scene.cpp: 3.2 m per second of scene time + 30 m), so finishing it is
  // within reach of a policy that drives more slowly than the operator.
  if (o.scenario == "driving") s.scene_duration_s = 0.4 * o.duration_s;
  return s;
}

EventMark mark_of(const sim::SimEvent& e) {
  EventMark m;
  m.kind = e.kind;
  m.t = e.t;
  const auto j = nlohmann::json::parse(e.json, nullptr, false);
  if (j.is_object()) {
    m.on_target = j.value("on_target", false);
    m.m3 = j.value("m3", 0.0);
  }
  return m;
}

namespace {

// The scripted operator alone on the same seed: its route and cycles.
struct Reference {
  std::vector<Point2> path;
  std::vector<double> dumps;
  double tunnel_progress_m = 0;
};

Reference expert_reference(const DriveOptions& o, int episode) {
  sim::Session session(sim_options(o, episode), 0, sim::SessionOptions{});
  Reference r;
  while (!session.done()) {
    session.step(nullptr);
    const auto& s = session.machine().state();
    r.path.push_back({s.x, s.y});
  }
  std::vector<EventMark> marks;
  for (const auto& e : session.events()) marks.push_back(mark_of(e));
  r.dumps = completed_cycles(marks);
  r.tunnel_progress_m = session.tunnel_progress_m();
  session.finish();
  return r;
}

PlannedPath planned_path(const runtime::Chunk& c, double t0_s, double x, double y, double yaw, double step_s) {
  PlannedPath p;
  p.t0_s = t0_s;
  p.step_s = step_s;
  p.points.push_back({x, y});
  const double cs = std::cos(yaw), sn = std::sin(yaw);
  for (int k = 0; k < c.steps; ++k) {
    const auto& a = c.actions[k];
    const Point2 last = p.points.back();
    p.points.push_back({last.x + cs * a[runtime::kDx] - sn * a[runtime::kDy], last.y + sn * a[runtime::kDx] + cs * a[runtime::kDy]});
    p.vx.push_back(a[runtime::kVx]);
  }
  return p;
}

}  // namespace

namespace {

// The in-flight inference: the chunk and when it becomes available.
struct Pending {
  bool active = false;
  int64_t ready_ns = 0;
  runtime::Chunk chunk;
  double t0_s = 0, x = 0, y = 0, yaw = 0;  // the machine at the observation, for the path
};

class EpisodeRun {
 public:
  EpisodeRun(const DriveOptions& o, int episode, ChunkSource& source)
      : o_(o),
        source_(source),
        session_(sim_options(o, episode), 0, sim::SessionOptions{"", true}),
        live_(std::make_shared<data::LiveRecording>(episode_stem(episode), o.scenario)),
        injector_(runtime::FaultPlan::parse(o.faults), static_cast<int64_t>(session_.start_ns())),
        controller_(controller_config(o, source)) {
    r_.seed = o.seed + static_cast<uint64_t>(episode);
    r_.scenario = o.scenario;
    if (!o.out_dir.empty() && o.record) r_.mcap = (std::filesystem::path(o.out_dir) / (episode_stem(episode) + ".mcap")).string();
    log_ = std::make_unique<EpisodeLog>(r_.mcap);
  }

  sim::Session& session() { return session_; }

  EpisodeResult run(const std::function<void(double)>& progress) {
    const auto wall0 = std::chrono::steady_clock::now();
    double reported = 0;
    while (!session_.done()) {
      const int64_t t = static_cast<int64_t>(session_.now_ns());
      const double c0 = thread_cpu_s();
      deliver(t);
      take_chunk(t);
      const runtime::TickOutput out = tick(t);
      const double c1 = thread_cpu_s();
      if (!pending_.active) start_inference(t);
      const double c2 = thread_cpu_s();
      session_.step(&out.command);
      const double c3 = thread_cpu_s();
      tick_us_.push_back((c1 - c0) * 1e6);
      r_.cpu.runtime_s += c1 - c0, r_.cpu.inference_s += c2 - c1, r_.cpu.simulator_s += c3 - c2;
      log_events();
      if (++ticks_ % 25 == 0) live_->prune(data::LiveRecording::horizon(source_.data_config(), t));
      if (progress && session_.time_s() - reported >= 1) progress(session_.time_s() - reported), reported = session_.time_s();
    }
    if (progress && session_.time_s() > reported) progress(session_.time_s() - reported);
    finish();
    r_.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    r_.cpu.tick_p50_us = quantile(tick_us_, 0.5);
    r_.cpu.tick_p99_us = quantile(tick_us_, 0.99);
    return std::move(r_);
  }

  void set_reference(Reference ref) { reference_ = std::move(ref); }

 private:
  static runtime::ControllerConfig controller_config(const DriveOptions& o, const ChunkSource& source) {
    runtime::ControllerConfig c;
    c.executor.kind = o.executor;
    c.executor.receding_steps = o.receding_steps;
    c.watchdog.model_uses_lidar = source.uses_lidar();
    c.watchdog.continue_without_camera = o.continue_without_camera;
    return c;
  }
  double since_start_s(int64_t t) const { return (t - static_cast<int64_t>(session_.start_ns())) * 1e-9; }

  void deliver(int64_t t);
  void take_chunk(int64_t t);
  runtime::TickOutput tick(int64_t t);
  void start_inference(int64_t t);
  void log_events();
  void finish();

  const DriveOptions& o_;
  ChunkSource& source_;
  sim::Session session_;
  std::shared_ptr<data::LiveRecording> live_;
  FaultInjector injector_;
  runtime::Controller controller_;
  MessageSummarizer summarizer_;
  std::unique_ptr<EpisodeLog> log_;
  EpisodeResult r_;
  Reference reference_;
  Pending pending_;
  std::vector<sim::SimMessage> sim_messages_;
  std::vector<WireMessage> wire_;
  std::map<int64_t, PlannedPath> plans_;  // by observation stamp, the recent ones
  std::vector<double> latencies_ms_, compute_ms_, tick_us_;
  runtime::Mode mode_ = runtime::Mode::Stopped;
  size_t events_logged_ = 0;
  int64_t accel_obs_ = -1;  // observation stamp of the plan whose acceleration is counted
  int64_t ticks_ = 0;
  io::msg::DiagnosticArray status_msg_;
  io::msg::Path path_msg_;
};

void EpisodeRun::deliver(int64_t t) {
  sim_messages_.clear();
  session_.take_messages(&sim_messages_);
  for (auto& m : sim_messages_) {
    // The runtime's own commands are logged by tick() and the events by
    // log_events(); the simulator's copies of them are not sensor messages.
    if (m.topic == sim::kCommand || m.topic == sim::kBev || m.topic >= sim::kTopicCount) continue;
    injector_.push({sim::topic_name(m.topic), static_cast<int64_t>(m.stamp_ns), static_cast<int64_t>(m.log_ns), m.data});
  }
  wire_.clear();
  injector_.release(t, &wire_);
  for (const WireMessage& m : wire_) {
    log_->write(m.topic, m.arrival_ns, *m.data);
    live_->add(m.topic, static_cast<uint64_t>(m.arrival_ns), m.data);
    if (const auto stream = stream_of_topic(m.topic)) {
      const SummaryResult s = summarizer_.summarize(*stream, m.data->data(), m.data->size());
      controller_.on_message(s.summary);
    }
  }
}

void EpisodeRun::take_chunk(int64_t t) {
  if (!pending_.active || pending_.ready_ns > t) return;
  pending_.active = false;
  pending_.chunk.arrival_ns = pending_.ready_ns;
  if (controller_.on_chunk(pending_.chunk) == runtime::ChunkStatus::BadSteps) return;
  ++r_.chunks;
  latencies_ms_.push_back((pending_.ready_ns - pending_.chunk.obs_stamp_ns) * 1e-6);
  plans_[pending_.chunk.obs_stamp_ns] = planned_path(pending_.chunk, pending_.t0_s, pending_.x, pending_.y, pending_.yaw,
                                                     controller_.config().executor.step_ns() * 1e-9);
  while (plans_.size() > 8) plans_.erase(plans_.begin());
  dds::fill_path_message(pending_.chunk, controller_.config().executor.step_ns(), &path_msg_);
  log_->write("/policy/path", t, io::encode(path_msg_));
}

runtime::TickOutput EpisodeRun::tick(int64_t t) {
  const runtime::Executor& ex = controller_.executor();
  const bool had_plan = !ex.idle();
  const int64_t old_obs = had_plan ? ex.plan_obs_ns() : 0;
  const runtime::TickOutput out = controller_.tick(t);
  const double ts = since_start_s(t);
  if (had_plan && !ex.idle() && ex.plan_obs_ns() != old_obs && plans_.count(old_obs) && plans_.count(ex.plan_obs_ns())) {
    const Boundary b = compare_plans(plans_[old_obs], plans_[ex.plan_obs_ns()], ts);
    r_.max_chunk_jump = std::max(r_.max_chunk_jump, b.jump_m);
    if (b.both_moving) r_.min_boundary_cosine = std::min(r_.min_boundary_cosine, b.cosine);
  }
  // Once per executed plan: its acceleration does not change while it runs.
  if (!ex.idle() && ex.plan_obs_ns() != accel_obs_) {
    const auto it = plans_.find(ex.plan_obs_ns());
    if (it != plans_.end()) {
      r_.max_chunk_accel = std::max(r_.max_chunk_accel, chunk_acceleration(it->second));
      accel_obs_ = ex.plan_obs_ns();
    }
  }
  log_->write("/vehicle/command", t, io::encode(out.command));
  if (out.publish_status) {
    dds::fill_status_message(controller_.status(), t, &status_msg_);
    log_->write("/runtime/status", t, io::encode(status_msg_));
  }
  if (out.mode_changed || r_.ticks.empty()) {
    if (out.mode == runtime::Mode::Stopping && mode_ != runtime::Mode::Stopping && mode_ != runtime::Mode::Stopped)
      ++r_.safety_stops;
    r_.transitions.push_back({ts, out.mode});
  }
  mode_ = out.mode;
  r_.mode_s[static_cast<size_t>(out.mode)] += kTickNs * 1e-9;
  const auto& s = session_.machine().state();
  r_.ticks.push_back({ts, s.x, s.y, s.yaw, s.speed, out.command.vx, out.command.articulation, out.command.boom_rate,
                      out.command.bucket_rate, out.mode});
  return out;
}

void EpisodeRun::start_inference(int64_t t) {
  runtime::InferenceRequest request;
  controller_.fill_request(t, &request);
  std::string why;
  const auto c0 = std::chrono::steady_clock::now();
  if (!source_.compute(request, *live_, &pending_.chunk, &why)) {
    ++r_.compute_failures;
    return;
  }
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - c0).count();
  compute_ms_.push_back(ms);
  const double latency_ms = o_.latency.measured ? ms : o_.latency.fixed_ms;
  // Chunks arrive on the tick grid: the first tick at or after the ready time.
  const int64_t ready = t + static_cast<int64_t>(std::ceil(latency_ms * 1e6 / kTickNs)) * kTickNs;
  const auto& s = session_.machine().state();
  pending_.active = true;
  pending_.ready_ns = ready;
  pending_.chunk.obs_stamp_ns = request.obs_stamp_ns;
  pending_.t0_s = since_start_s(request.obs_stamp_ns);
  pending_.x = s.x, pending_.y = s.y, pending_.yaw = s.yaw;
}

void EpisodeRun::log_events() {
  const auto& events = session_.events();
  for (; events_logged_ < events.size(); ++events_logged_) {
    const sim::SimEvent& e = events[events_logged_];
    r_.events.push_back(mark_of(e));
    const int64_t at = static_cast<int64_t>(session_.start_ns()) + static_cast<int64_t>(std::llround(e.t * 1e9));
    log_->write("/ground_truth/events", at, io::encode(io::msg::String{e.json}));
  }
}

void EpisodeRun::finish() {
  const sim::SequenceResult sr = session_.finish();
  r_.duration_s = o_.duration_s;
  r_.dumped_m3 = session_.machine().state().dumped_on_target;
  const std::vector<double> dumps = completed_cycles(r_.events);
  r_.cycles = static_cast<int>(dumps.size());
  r_.mean_cycle_s = mean_cycle_s(dumps);
  r_.expert_cycles = static_cast<int>(reference_.dumps.size());
  r_.expert_mean_cycle_s = mean_cycle_s(reference_.dumps);
  r_.tunnel_progress_m = session_.tunnel_progress_m();
  r_.expert_tunnel_progress_m = reference_.tunnel_progress_m;
  r_.tunnel_length_m = sr.tunnel_length_m;
  for (const auto& e : r_.events) r_.tunnel_exit |= e.kind == "tunnel_exit";
  r_.collisions = session_.collisions();
  r_.min_clearance_m = session_.min_clearance_m();
  std::vector<Point2> path;
  std::vector<double> cmd_vx;
  for (const auto& k : r_.ticks) path.push_back({k.x, k.y}), cmd_vx.push_back(k.cmd_vx);
  r_.path_deviation_m = mean_deviation(path, reference_.path);
  r_.expert_path = reference_.path;
  r_.jerk_rms = second_difference_rms(cmd_vx, kTickNs * 1e-9);
  r_.deadline_misses = controller_.status().deadline_misses;
  r_.inference_p50_ms = quantile(latencies_ms_, 0.5);
  r_.inference_p99_ms = quantile(latencies_ms_, 0.99);
  r_.compute_p50_ms = quantile(compute_ms_, 0.5);
  r_.compute_p99_ms = quantile(compute_ms_, 0.99);
  r_.faults = injector_.counters();
  r_.success = r_.collisions == 0 && (o_.scenario == "driving" ? r_.tunnel_exit : r_.cycles >= 1);
  log_->close({{"policy", source_.name()}, {"scenario", o_.scenario}, {"seed", std::to_string(r_.seed)},
               {"executor", runtime::executor_kind_name(o_.executor)}, {"latency", o_.latency.name()},
               {"faults", o_.faults.empty() ? "none" : o_.faults}});
}

}  // namespace

EpisodeResult run_episode(const DriveOptions& options, int episode, ChunkSource* source,
                          const std::function<void(double)>& progress) {
  std::unique_ptr<ChunkSource> own;
  std::unique_ptr<EpisodeRun> run;
  // The expert reads the session of the run it drives, made just below.
  auto target = std::make_shared<EpisodeRun*>(nullptr);
  if (!source) {
    if (source_kind(options.policy) == SourceKind::Model)
      throw_bad_input("run_episode: a checkpoint policy needs its ChunkSource");
    if (source_kind(options.policy) == SourceKind::Expert)
      own = make_expert_source([target] { return (*target)->session().expert_command(); });
    else
      own = make_zero_source();
    source = own.get();
  }
  run = std::make_unique<EpisodeRun>(options, episode, *source);
  *target = run.get();
  run->set_reference(expert_reference(options, episode));
  return run->run(progress);
}

}  // namespace sensvla::loop
