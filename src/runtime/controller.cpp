// The control tick of controller.h.
#include "runtime/controller.h"

#include <cmath>
#include <limits>

namespace sensvla::runtime {
namespace {

constexpr double kNsToMs = 1e-6;

bool is_stop(Mode m) { return m == Mode::Stopping || m == Mode::Stopped; }

io::msg::Time ros_time(int64_t ns) {
  io::msg::Time t;
  int64_t sec = ns / 1'000'000'000, nsec = ns % 1'000'000'000;
  if (nsec < 0) {
    nsec += 1'000'000'000;
    --sec;
  }
  t.sec = static_cast<int32_t>(sec);
  t.nanosec = static_cast<uint32_t>(nsec);
  return t;
}

}  // namespace

Controller::Controller(const ControllerConfig& config)
    : config_(config),
      watchdog_(config.watchdog),
      executor_(Executor::make(config.executor)),
      latency_(config.latency_window, config.latency_quantile),
      measured_vx_(std::numeric_limits<double>::quiet_NaN()),
      measured_articulation_(std::numeric_limits<double>::quiet_NaN()) {
  out_.command.header.frame_id = "base_link";  // short: the string's own buffer, copied without allocating
  status_.reason = watchdog_.reason();
}

void Controller::on_message(const MessageSummary& summary) noexcept {
  watchdog_.on_message(summary);
  if (summary.stream == StreamId::Odom && std::isfinite(summary.vx)) measured_vx_ = summary.vx;
  if (summary.stream == StreamId::Joints && std::isfinite(summary.articulation)) {
    measured_articulation_ = summary.articulation;
  }
}

ChunkStatus Controller::on_chunk(const Chunk& chunk) noexcept {
  if (chunk.steps < 1 || chunk.steps > kMaxChunkSteps) return ChunkStatus::BadSteps;
  for (int k = 0; k < chunk.steps; ++k) {
    for (double v : chunk.actions[static_cast<size_t>(k)]) {
      if (!std::isfinite(v)) return ChunkStatus::NonFinite;
    }
  }
  slot_.write_slot() = chunk;
  return slot_.publish() ? ChunkStatus::Replaced : ChunkStatus::Accepted;
}

void Controller::take_chunk(int64_t now_ns) noexcept {
  const Chunk* chunk = slot_.take();
  if (chunk == nullptr) return;
  if (!executor_->offer(*chunk)) {
    ++status_.chunks_refused;
    return;
  }
  const int64_t arrival = chunk->arrival_ns < 0 ? now_ns : chunk->arrival_ns;
  last_arrival_ns_ = arrival;
  newest_obs_ns_ = chunk->obs_stamp_ns;
  have_chunk_ = true;
  miss_counted_ = false;
  latency_.add(arrival - chunk->obs_stamp_ns);
  ++status_.chunks;
  status_.inference_ms = static_cast<double>(arrival - chunk->obs_stamp_ns) * kNsToMs;
  status_.latency_estimate_ms = static_cast<double>(latency_.estimate_ns()) * kNsToMs;
}

CommandValues Controller::command(int64_t now_ns, Mode mode, TickOutput* out) noexcept {
  const double dt = static_cast<double>(config_.executor.tick_ns) * 1e-9;
  out->from_plan = false;
  out->action = Action{};
  if (is_stop(mode)) {
    executor_->reset();
    return stop_command(prev_, dt, config_.limits);
  }
  Action a;
  if (!executor_->action_at(now_ns, &a)) return stop_command(prev_, dt, config_.limits);  // no plan yet: hold
  driven_ = true;
  out->from_plan = true;
  out->action = a;
  const CommandValues want{a[kVx], a[kSteer], a[kArmRate], a[kBucketRate]};
  return limit_command(want, prev_, dt, config_.limits);
}

TickOutput Controller::tick(int64_t now_ns) noexcept {
  if (!driven_) {
    if (std::isfinite(measured_vx_)) prev_.vx = measured_vx_;
    if (std::isfinite(measured_articulation_)) prev_.articulation = measured_articulation_;
  }
  take_chunk(now_ns);
  if (have_chunk_ && !miss_counted_ && now_ns - last_arrival_ns_ > config_.inference_deadline_ns) {
    ++status_.deadline_misses;
    miss_counted_ = true;
  }
  const Mode mode = watchdog_.update(now_ns, have_chunk_ ? last_arrival_ns_ : -1, prev_.vx);
  prev_ = command(now_ns, mode, &out_);

  out_.command.header.stamp = ros_time(now_ns);
  out_.command.vx = prev_.vx;
  out_.command.articulation = prev_.articulation;
  out_.command.boom_rate = prev_.boom_rate;
  out_.command.bucket_rate = prev_.bucket_rate;
  out_.mode = mode;
  out_.mode_changed = watchdog_.changed();
  out_.publish_status = !published_ || out_.mode_changed || now_ns - last_publish_ns_ >= config_.status_period_ns;
  if (out_.publish_status) {
    published_ = true;
    last_publish_ns_ = now_ns;
  }

  status_.mode = mode;
  status_.level = mode_level(mode);
  status_.reason = watchdog_.reason();
  status_.chunk_age_ms = have_chunk_ ? static_cast<double>(now_ns - newest_obs_ns_) * kNsToMs : -1;
  status_.chunks_overwritten = slot_.overwritten();
  return out_;
}

void Controller::fill_request(int64_t now_ns, InferenceRequest* out) const noexcept {
  out->obs_stamp_ns = now_ns;
  out->input = watchdog_.model_input();
  out->latency_estimate_ns = latency_.estimate_ns();
  out->guided = config_.executor.kind == ExecutorKind::Rtc;
  out->prefix_steps =
      out->guided ? executor_->prefix(now_ns, out->latency_estimate_ns, out->prefix.data(), kMaxChunkSteps) : 0;
  out->prefix_rows = out->prefix_steps;
  if (out->prefix_steps == 0) return;
  const int64_t step = config_.executor.step_ns();
  for (int k = out->prefix_steps; k < out->prefix_steps + config_.rtc_soft_steps && k < kMaxChunkSteps; ++k) {
    if (!executor_->plan_at(now_ns + k * step, &out->prefix[static_cast<size_t>(k)])) break;
    out->prefix_rows = k + 1;
  }
}

}  // namespace sensvla::runtime
