// The ROS 2 sensor messages (SPEC §2) as the runtime's watchdog sees them:
// which watched stream a topic feeds, and the MessageSummary of one CDR
// payload (runtime/watchdog.h). Shared by `sensvla drive` and the DDS node,
// so a message is judged the same way in simulation and live.
//
//   camera   CompressedImage (JPEG) or rgb8 Image: decoded, black scan and
//            the hash of the decoded pixels
//   lidar    PointCloud2 with float32 x, y, z: finite points, hash of the bytes
//   imu      angular velocity, linear acceleration and orientation
//   odom     pose, twist; vx for the stop rule; hash only while moving
//   joints   positions and velocities; the articulation angle
//
// A payload that does not decode is reported as not finite (the watchdog
// then treats the stream as invalid) rather than thrown: a live node counts
// and drops bad messages, it never dies of one. Not thread-safe: one
// summariser per thread (it keeps its decode buffers).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "runtime/streams.h"
#include "runtime/watchdog.h"

namespace sensvla::loop {

// The watched stream a topic feeds; nullopt for every other topic
// (camera_info, /tf_static, /task/prompt, /vehicle/command, ...).
std::optional<runtime::StreamId> stream_of_topic(const std::string& topic);
// The topic a stream's messages arrive on (compressed camera topics).
const char* topic_of_stream(runtime::StreamId stream);

struct SummaryResult {
  runtime::MessageSummary summary;
  bool decoded = true;  // false: the payload did not decode (summary.finite = false)
  std::string error;    // why, when !decoded
};

class MessageSummarizer {
 public:
  MessageSummarizer();
  ~MessageSummarizer();
  // `raw_image` selects sensor_msgs/msg/Image for a camera topic.
  SummaryResult summarize(runtime::StreamId stream, const uint8_t* data, size_t size, bool raw_image = false);

 private:
  struct Buffers;
  std::unique_ptr<Buffers> buffers_;
};

}  // namespace sensvla::loop
