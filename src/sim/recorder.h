// Writes one simulated sequence as MCAP with the topics and types of SPEC §2.
// Messages are queued by log time (acquisition stamp + transport latency)
// and written in log-time order once no earlier message can still arrive,
// like a recorder on the machine would; outages, missing calibration and
// dropped messages are applied here, so the sensor models never know.
// Encoded payloads are shared (add() returns them), so a session's tap
// (sim/session.h) delivers the same bytes without a copy. An empty path
// records to no file: messages are queued and released as for one.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "io/mcap_writer.h"
#include "io/ros_messages.h"

namespace sensvla::sim {

// Topics of SPEC §2, in channel order.
enum Topic : int {
  kLidarFront, kLidarRear, kCameraFront, kCameraRear, kInfoFront, kInfoRear,
  kImuFront, kImuRear, kImuCab, kOdom, kJoints, kCommand, kTfStatic, kPrompt, kBev, kTopicCount
};
// /ground_truth/events (std_msgs/msg/String, SPEC §10): recorded only by
// closed-loop sessions (a Recorder built with events = true), never in the
// datasets, whose channels stay the kTopicCount above.
inline constexpr int kEvents = kTopicCount;
// /ground_truth/camera_{front,rear}/labels (sensor_msgs/msg/Image, 16UC2,
// docs/sim.md "Camera labels"): recorded only when SimOptions::camera_labels
// asks (a Recorder built with camera_labels = true), after kEvents.
inline constexpr int kLabelsFront = kTopicCount + 1, kLabelsRear = kTopicCount + 2;
const char* topic_name(int topic);
const char* topic_type(int topic);

struct Outage {
  int topic = -1;
  uint64_t start_ns = 0, end_ns = 0;  // stamps in [start, end) are not recorded
};

class Recorder {
 public:
  using Payload = std::shared_ptr<const std::vector<uint8_t>>;
  // path "" = no file; events adds the kEvents channel after the others,
  // camera_labels the two label channels after those.
  Recorder(const std::string& path, io::WriterOptions options, bool events = false, bool camera_labels = false);
  void set_outage(Outage o) { outage_ = o; }
  // Queues an encoded message; stamp is the header stamp (acquisition time).
  // Returns the encoded bytes, or nullptr when the outage suppressed it.
  template <class T>
  Payload add(int topic, uint64_t stamp_ns, uint64_t log_ns, const T& message) {
    if (outage_.topic == topic && stamp_ns >= outage_.start_ns && stamp_ns < outage_.end_ns) {
      ++suppressed_;
      return nullptr;
    }
    Payload data = std::make_shared<const std::vector<uint8_t>>(io::encode(message));
    queue_.emplace(std::make_tuple(log_ns, order_++), Pending{topic, data});
    return data;
  }
  // Writes every queued message with log time <= up_to_ns.
  void flush(uint64_t up_to_ns);
  void write_metadata(const std::string& name, const std::map<std::string, std::string>& values);
  void close();

  uint64_t messages() const { return written_; }
  uint64_t suppressed() const { return suppressed_; }
  uint64_t bytes() const { return writer_ ? writer_->bytes_written() : 0; }

 private:
  struct Pending {
    int topic;
    Payload data;
  };
  std::unique_ptr<io::McapWriter> writer_;  // null: no file
  uint16_t channels_[kTopicCount + 3] = {};
  std::map<std::tuple<uint64_t, uint64_t>, Pending> queue_;
  uint64_t order_ = 0, written_ = 0, suppressed_ = 0;
  Outage outage_;
};

}  // namespace sensvla::sim
