// The runtime's outputs as the ROS 2 messages the node publishes (SPEC §10):
//
//   /runtime/status  diagnostic_msgs/msg/DiagnosticArray with one
//                    DiagnosticStatus "sensvla/runtime": level 0 nominal,
//                    1 no_camera/no_lidar, 2 stopping/stopped; message = the
//                    mode; values mode, reason, inference_ms, chunk_age_ms,
//                    deadline_misses (key/value strings; times in ms with
//                    one decimal, -1 before the first chunk)
//   /policy/path     nav_msgs/msg/Path in base_link at the chunk's
//                    observation time t0: pose 0 at the origin, pose k+1 =
//                    pose k + (dx, dy) of step k (SPEC §1: the running sum
//                    is the ego path), stamped t0 + k·S; steps + 1 poses,
//                    the last at t0 + steps·S (2 s for 10 steps of 0.2 s).
//                    The chunk carries no heading, so orientations are the
//                    identity (RViz draws a Path as its positions).
//
// Filling into an existing message reuses its strings and vectors, so a node
// publishing every tick allocates only while the reason text grows.
// Torch-free; no Fast DDS header.
#pragma once

#include <cstdint>

#include "io/runtime_messages.h"
#include "runtime/controller.h"

namespace sensvla::dds {

inline constexpr const char* kRuntimeStatusName = "sensvla/runtime";

void fill_status_message(const runtime::RuntimeStatus& status, int64_t stamp_ns, io::msg::DiagnosticArray* out);
io::msg::DiagnosticArray status_message(const runtime::RuntimeStatus& status, int64_t stamp_ns);

// `stride_ns` is the time between chunk steps (SPEC §1: 5 ticks, 200 ms).
void fill_path_message(const runtime::Chunk& chunk, int64_t stride_ns, io::msg::Path* out);
io::msg::Path path_message(const runtime::Chunk& chunk, int64_t stride_ns);

}  // namespace sensvla::dds
