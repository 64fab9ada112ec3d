// A DDS participant on eProsima Fast DDS 2.9 that speaks ROS 2's wire
// (SPEC §11, topics.h): writers and readers of serialized ROS 2 messages on
// `rt/...` topics, with the QoS of the topic table.
//
//   Participant p({.domain = 7, .transport = Transport::Loopback});
//   Writer w = p.create_writer(topic_spec("/vehicle/command"));
//   (void)w.write(command);                       // io::encode, then published as is
//   Reader r = p.create_reader(topic_spec("/sensors/imu_cab"),
//                              [](const Sample& s) { ... s.data, s.size, s.receive_ns ... });
//
// One generic Fast DDS TopicDataType carries every type: its samples are the
// serialized payload (encapsulation + CDR body) under the type's ROS 2 DDS
// name, so the bytes on the wire are exactly io::encode()'s and no code is
// generated from the message definitions. Unkeyed topics (as ROS 2's).
//
// Receive path: every sample is checked before the callback sees it
// (payload.h: size limit, then a full decode with our codecs, which also
// tells the 0-3 bytes of alignment padding the wire adds from the message,
// so a sample is exactly the sender's io::encode() bytes); a bad one is
// counted and dropped, its error kept as `last_error`, and nothing is
// thrown into Fast DDS. Typed readers decode into a message reused from one
// sample to the next.
//
// Threading: callbacks run on a Fast DDS receive thread; one reader's
// callbacks never overlap (a per-reader mutex around the take loop), those
// of different readers may. A callback should hand the sample on (copy into
// a queue or slot) and return: while it runs, that reader's samples wait.
// Writer::write may be called from any thread. Creating and destroying
// writers and readers is serialised on the participant. Destroying a Reader
// waits for its running callback, so the callback's captures may be freed
// after it. Writers and readers keep their participant alive.
//
// Errors: construction failures (no transport, a bad domain, a type name
// clash) throw sensvla::Error; write() is noexcept and returns false when
// Fast DDS refuses the sample.
//
// This header includes no Fast DDS header (pimpl), so code using the node
// compiles without them.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dds/payload.h"
#include "dds/topics.h"
#include "io/ros_messages.h"

namespace sensvla::dds {

enum class Transport : uint8_t {
  // Fast DDS's built-in transports, as a ROS 2 node on rmw_fastrtps uses
  // them: shared memory to Fast DDS peers on the same host, UDPv4 with
  // multicast discovery to everyone else (Cyclone DDS peers, other hosts).
  Default,
  // UDPv4 on 127.0.0.1 only, unicast discovery to the local participant
  // ports, no multicast, no shared memory: tests and benchmarks (nothing
  // leaves the host, and it is the path an independent DDS talks over).
  Loopback,
  // Loopback plus Fast DDS shared memory between Fast DDS peers.
  LoopbackShm,
};
// "default", "loopback", "loopback-shm"; parse_transport throws BadInput otherwise.
const char* transport_name(Transport t);
Transport parse_transport(const std::string& name);

// Fast DDS hands samples between participants of one process directly,
// bypassing the transport (its default). Process-wide; call before the first
// participant is created. Tests switch it off so that their samples cross
// the loopback wire as another process's would.
void set_intraprocess_delivery(bool enabled);

struct ParticipantOptions {
  int domain = -1;  // < 0: ROS_DOMAIN_ID (default 0)
  Transport transport = Transport::Default;
  std::string name = "sensvla";
  // Loopback: discovery announces itself to this many participant ports
  // per domain on 127.0.0.1, so at most this many participants on one
  // domain find each other (Fast DDS's default is 4).
  int max_local_participants = 10;
  // UDP socket buffers (the kernel caps them at net.core.[rw]mem_max):
  // room for a few 1.5 MB lidar sweeps, whose fragments arrive in a burst.
  uint32_t socket_buffer_bytes = 4u << 20;
};

// One received sample, valid during the callback.
struct Sample {
  const uint8_t* data = nullptr;  // encapsulation + CDR body: the message's serialization
  size_t size = 0;                // without the wire's alignment padding (payload.h check_received)
  size_t wire_size = 0;           // as received, padding included
  int64_t receive_ns = 0;  // when Fast DDS received it, system clock (ROS time)
  int64_t source_ns = 0;   // the writer's source timestamp, system clock of the writer's host
};
using SampleCallback = std::function<void(const Sample&)>;

struct ReaderOptions {
  bool validate = true;             // payload.h check before the callback
  size_t max_payload = 64u << 20;   // larger samples are dropped (counted as oversize)
  int depth = 0;                    // history depth; 0: the topic's QoS depth
};

struct ReaderStats {
  uint64_t accepted = 0;   // handed to the callback
  uint64_t malformed = 0;  // failed the payload check
  uint64_t oversize = 0;   // larger than max_payload
  uint64_t lost = 0;       // Fast DDS's lost-sample count (gaps a best-effort reader saw)
  uint64_t callback_errors = 0;  // the callback threw (the sample is not counted as accepted)
  std::string last_error;  // the newest check failure, "" if none
};

// The check of a typed reader: decoding into a message it owns.
template <class T>
class DecodingCheck final : public PayloadCheck {
 public:
  void check(const uint8_t* data, size_t size) override { io::decode_into(data, size, &message_); }
  bool full() const override { return true; }
  const T& message() const { return message_; }

 private:
  T message_;
};

class Participant;

class Writer {
 public:
  Writer();
  ~Writer();
  Writer(Writer&&) noexcept;
  Writer& operator=(Writer&&) noexcept;

  // Publishes one serialized message (encapsulation + body) as it is; the
  // caller vouches for it (the bridge checks recordings first). False when
  // the writer is empty, the size is not below 4 GiB, or Fast DDS refuses.
  [[nodiscard]] bool write(const uint8_t* data, size_t size) noexcept;
  [[nodiscard]] bool write(const std::vector<uint8_t>& payload) noexcept {
    return write(payload.data(), payload.size());
  }
  template <class T>
  [[nodiscard]] bool write_message(const T& message) {
    return write(io::encode(message));
  }

  int matched_readers() const noexcept;
  // Waits until at least `n` readers are matched or `timeout_ns` has passed
  // (polls every 5 ms); returns whether they are.
  bool wait_for_readers(int n, int64_t timeout_ns) const;
  // Waits until every sample has left: acknowledged by every matched reader
  // (reliable) or handed to the transport (best-effort, whose samples Fast
  // DDS may still hold in its send queue), or `timeout_ns`; true when so.
  // Call before destroying a writer whose last samples matter.
  bool wait_for_acknowledgments(int64_t timeout_ns) const;
  uint64_t written() const noexcept;
  const TopicSpec& spec() const;
  explicit operator bool() const { return impl_ != nullptr; }

  struct Impl;

 private:
  friend class Participant;
  std::unique_ptr<Impl> impl_;
};

class Reader {
 public:
  Reader();
  ~Reader();
  Reader(Reader&&) noexcept;
  Reader& operator=(Reader&&) noexcept;

  ReaderStats stats() const;
  int matched_writers() const noexcept;
  bool wait_for_writers(int n, int64_t timeout_ns) const;
  const TopicSpec& spec() const;
  explicit operator bool() const { return impl_ != nullptr; }

  struct Impl;

 private:
  friend class Participant;
  std::unique_ptr<Impl> impl_;
};

class Participant {
 public:
  explicit Participant(const ParticipantOptions& options = {});
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  Writer create_writer(const TopicSpec& spec);
  Reader create_reader(const TopicSpec& spec, SampleCallback callback, const ReaderOptions& options = {});

  // A reader that decodes every sample as T (the topic's type must be T's)
  // into one message reused from sample to sample, and hands it over with
  // its sample; samples that do not decode are counted and dropped.
  template <class T>
  Reader create_reader(const TopicSpec& spec, std::function<void(const T&, const Sample&)> callback,
                       const ReaderOptions& options = {}) {
    check_type(spec, io::ros_type_name<T>());
    auto check = std::make_unique<DecodingCheck<T>>();
    const T* message = &check->message();
    return create_reader_impl(
        spec, std::move(check), [message, callback = std::move(callback)](const Sample& s) { callback(*message, s); },
        options);
  }

  int domain() const;
  Transport transport() const;
  // The participant's GUID prefix in hex (12 bytes), for logs.
  std::string guid_prefix() const;

  struct Impl;

 private:
  static void check_type(const TopicSpec& spec, const char* type);
  // `check` (null: none) runs before `callback`; its errors count as malformed.
  Reader create_reader_impl(const TopicSpec& spec, std::unique_ptr<PayloadCheck> check, SampleCallback callback,
                            const ReaderOptions& options);
  std::shared_ptr<Impl> impl_;
};

}  // namespace sensvla::dds
