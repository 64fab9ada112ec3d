// `inspect --frame T --png OUT`: what the machine saw at time T of a
// recording, as one picture: the front and rear camera frames (latest at
// or before T) side by side, and below them a bird's-eye view of both
// lidars' sweeps of the last 0.5 s fused into the lidar_front frame at T
// (extrinsics from /tf_static, ego-motion from /vehicle/odom, as SPEC §3
// assembles a sample), coloured by height, with a 10 m grid and the machine.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace sensvla::sim {

struct FrameRender {
  uint64_t stamp_ns = 0;                     // T as an absolute stamp
  uint64_t front_stamp_ns = 0, rear_stamp_ns = 0;  // 0 when that camera had no frame
  int sweeps = 0;
  uint64_t points = 0;
  std::vector<std::string> notes;            // what was missing (one line each)
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;                  // (height, width, 3)
};

// t_s: seconds since the recording's first message. BadInput when T lies
// outside the recording or the file is not a readable MCAP.
FrameRender render_frame(const std::string& path, double t_s);

}  // namespace sensvla::sim
