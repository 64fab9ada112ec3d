// RuntimeStatus -> DiagnosticArray, Chunk -> Path (runtime_topics.h).
#include "dds/runtime_topics.h"

#include <cstdio>

namespace sensvla::dds {

namespace {

void set_value(io::msg::KeyValue* kv, const char* key, const char* value) {
  kv->key = key;
  kv->value = value;
}

void set_number(io::msg::KeyValue* kv, const char* key, double value) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", value);
  set_value(kv, key, buf);
}

}  // namespace

void fill_status_message(const runtime::RuntimeStatus& status, int64_t stamp_ns, io::msg::DiagnosticArray* out) {
  out->header.stamp = io::time_from_ns(static_cast<uint64_t>(stamp_ns));
  out->header.frame_id.clear();
  out->status.resize(1);
  io::msg::DiagnosticStatus& s = out->status[0];
  s.level = static_cast<uint8_t>(status.level);
  s.name = kRuntimeStatusName;
  s.message = runtime::mode_name(status.mode);
  s.hardware_id.clear();
  s.values.resize(5);
  set_value(&s.values[0], "mode", runtime::mode_name(status.mode));
  set_value(&s.values[1], "reason", status.reason ? status.reason : "");
  set_number(&s.values[2], "inference_ms", status.inference_ms);
  set_number(&s.values[3], "chunk_age_ms", status.chunk_age_ms);
  char misses[24];
  std::snprintf(misses, sizeof(misses), "%lld", static_cast<long long>(status.deadline_misses));
  set_value(&s.values[4], "deadline_misses", misses);
}

io::msg::DiagnosticArray status_message(const runtime::RuntimeStatus& status, int64_t stamp_ns) {
  io::msg::DiagnosticArray out;
  fill_status_message(status, stamp_ns, &out);
  return out;
}

void fill_path_message(const runtime::Chunk& chunk, int64_t stride_ns, io::msg::Path* out) {
  const int steps = chunk.steps < 0 ? 0 : (chunk.steps > runtime::kMaxChunkSteps ? runtime::kMaxChunkSteps : chunk.steps);
  out->header.stamp = io::time_from_ns(static_cast<uint64_t>(chunk.obs_stamp_ns));
  out->header.frame_id = "base_link";
  out->poses.resize(static_cast<size_t>(steps) + 1);
  double x = 0, y = 0;
  for (int k = 0; k <= steps; ++k) {
    io::msg::PoseStamped& p = out->poses[static_cast<size_t>(k)];
    p.header.stamp = io::time_from_ns(static_cast<uint64_t>(chunk.obs_stamp_ns + k * stride_ns));
    p.header.frame_id = "base_link";
    p.pose.position = {x, y, 0};
    p.pose.orientation = {0, 0, 0, 1};
    if (k < steps) {
      x += chunk.actions[static_cast<size_t>(k)][2];  // dx (SPEC §1 action order)
      y += chunk.actions[static_cast<size_t>(k)][3];  // dy
    }
  }
}

io::msg::Path path_message(const runtime::Chunk& chunk, int64_t stride_ns) {
  io::msg::Path out;
  fill_path_message(chunk, stride_ns, &out);
  return out;
}

}  // namespace sensvla::dds
