// The Fast DDS side of participant.h: the one generic TopicDataType over
// serialized payloads, the transports, the QoS mapping and the listeners.
// This is the only translation unit of sensvla_dds that includes Fast DDS.
#include "dds/participant.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "core/error.h"
#include "core/log.h"
#include "dds/payload.h"
#include "io/msg_definitions.h"

namespace sensvla::dds {

namespace fdds = eprosima::fastdds::dds;
namespace frtps = eprosima::fastrtps;

namespace {

// A sample of the generic type: for writing, a view of the caller's bytes;
// for reading, the received bytes copied into `storage` (reused, so a
// reader stops allocating once it has seen its largest message).
struct RawMessage {
  const uint8_t* data = nullptr;
  uint32_t size = 0;
  std::vector<uint8_t> storage;
};

// The one TopicDataType: the payload *is* the serialized ROS 2 message,
// encapsulation header included, so serialising is a copy.
class RawCdrType final : public fdds::TopicDataType {
 public:
  explicit RawCdrType(const std::string& dds_type) {
    setName(dds_type.c_str());
    // Initial size of each preallocated payload; PREALLOCATED_WITH_REALLOC
    // grows a slot to the largest sample it has held.
    m_typeSize = 4096;
    m_isGetKeyDefined = false;  // unkeyed, as ROS 2 topics
    // No XTypes type object: ROS 2 peers match on the type name.
    auto_fill_type_object(false);
    auto_fill_type_information(false);
  }
  bool serialize(void* data, frtps::rtps::SerializedPayload_t* payload) override {
    const auto* m = static_cast<const RawMessage*>(data);
    if (m->size < 4 || payload->max_size < m->size) return false;
    std::memcpy(payload->data, m->data, m->size);
    payload->length = m->size;
    payload->encapsulation = m->data[1] == 0 ? CDR_BE : CDR_LE;
    return true;
  }
  bool deserialize(frtps::rtps::SerializedPayload_t* payload, void* data) override {
    auto* m = static_cast<RawMessage*>(data);
    m->storage.assign(payload->data, payload->data + payload->length);
    m->data = m->storage.data();
    m->size = payload->length;
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override {
    const uint32_t size = static_cast<const RawMessage*>(data)->size;
    return [size] { return size; };
  }
  void* createData() override { return new RawMessage(); }
  void deleteData(void* data) override { delete static_cast<RawMessage*>(data); }
  bool getKey(void*, frtps::rtps::InstanceHandle_t*, bool) override { return false; }
};

// Fast DDS logs to stdout by default, where a command's --json goes; its
// warnings and errors go to our stderr log instead.
class LogForward final : public fdds::LogConsumer {
 public:
  void Consume(const fdds::Log::Entry& e) override {
    if (e.kind == fdds::Log::Kind::Error) {
      SENSVLA_LOG(Warn) << "fastdds [" << e.context.category << "]: " << e.message;
    } else {
      SENSVLA_LOG(Debug) << "fastdds [" << e.context.category << "]: " << e.message;
    }
  }
};

void route_fastdds_log() {
  static std::once_flag once;
  std::call_once(once, [] {
    fdds::Log::ClearConsumers();
    fdds::Log::RegisterConsumer(std::make_unique<LogForward>());
    fdds::Log::SetVerbosity(fdds::Log::Kind::Warning);
  });
}

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

int64_t to_ns(const frtps::rtps::Time_t& t) {
  return int64_t{t.seconds()} * 1'000'000'000 + t.nanosec();
}

frtps::rtps::Locator_t loopback_locator() {
  frtps::rtps::Locator_t loc;
  loc.kind = LOCATOR_KIND_UDPv4;
  frtps::rtps::IPLocator::setIPv4(loc, 127, 0, 0, 1);
  loc.port = 0;  // Fast DDS fills in the RTPS port of the domain and participant
  return loc;
}

// Fast DDS numbers the participants of a process with an ever-growing
// counter, and a participant's unicast discovery port follows from its id;
// with unicast-only discovery the peers announce themselves to the ports of
// ids 0..max_local_participants-1 only, so a process that has created (and
// closed) that many participants would make its next one unreachable.
// Loopback participants therefore take the lowest id no live participant
// of this process holds (another process holding the same id's port moves
// Fast DDS to the next free port pair, which is still in the range).
class LocalIds {
 public:
  int acquire(int limit) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (int id = 0; id < limit; ++id) {
      if (used_.insert(id).second) return id;
    }
    throw_bad_input("more than " + std::to_string(limit) +
                    " loopback DDS participants in one process (ParticipantOptions::max_local_participants)");
  }
  void release(int id) {
    std::lock_guard<std::mutex> lock(mutex_);
    used_.erase(id);
  }

 private:
  std::mutex mutex_;
  std::set<int> used_;
};

LocalIds& local_ids() {
  static LocalIds ids;
  return ids;
}

fdds::DomainParticipantQos participant_qos(const ParticipantOptions& o) {
  fdds::DomainParticipantQos qos = fdds::DomainParticipantFactory::get_instance()->get_default_participant_qos();
  qos.name(o.name);
  if (o.transport == Transport::Default) {
    qos.transport().use_builtin_transports = true;
    qos.transport().send_socket_buffer_size = o.socket_buffer_bytes;
    qos.transport().listen_socket_buffer_size = o.socket_buffer_bytes;
    return qos;
  }
  qos.transport().use_builtin_transports = false;
  if (o.transport == Transport::LoopbackShm) {
    auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
    shm->segment_size(16u << 20);  // a few lidar sweeps in flight per participant
    qos.transport().user_transports.push_back(shm);
  }
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList.push_back("127.0.0.1");
  udp->sendBufferSize = o.socket_buffer_bytes;
  udp->receiveBufferSize = o.socket_buffer_bytes;
  udp->maxInitialPeersRange = static_cast<uint32_t>(std::max(1, o.max_local_participants));
  qos.transport().user_transports.push_back(udp);
  // Unicast discovery only: the initial peers are the participant ports of
  // the domain on 127.0.0.1; no multicast locator is announced.
  auto& builtin = qos.wire_protocol().builtin;
  builtin.initialPeersList.clear();
  builtin.initialPeersList.push_back(loopback_locator());
  builtin.metatrafficMulticastLocatorList.clear();
  builtin.metatrafficUnicastLocatorList.clear();
  builtin.metatrafficUnicastLocatorList.push_back(loopback_locator());
  qos.wire_protocol().default_multicast_locator_list.clear();
  if (o.transport == Transport::Loopback) {
    // With shared memory the defaults announce both transports' locators.
    qos.wire_protocol().default_unicast_locator_list.clear();
    qos.wire_protocol().default_unicast_locator_list.push_back(loopback_locator());
  }
  return qos;
}

template <class Q>
void apply_qos(const Qos& q, int depth, Q* qos) {
  qos->reliability().kind =
      q.reliability == Reliability::Reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
  qos->durability().kind =
      q.durability == Durability::TransientLocal ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
  qos->history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos->history().depth = depth;
  qos->endpoint().history_memory_policy = frtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
}

bool poll_until(int64_t timeout_ns, const std::function<bool()>& done) {
  const auto until = std::chrono::steady_clock::now() + std::chrono::nanoseconds(timeout_ns);
  while (!done()) {
    if (std::chrono::steady_clock::now() >= until) return done();
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

}  // namespace

void set_intraprocess_delivery(bool enabled) {
  frtps::LibrarySettingsAttributes settings = frtps::xmlparser::XMLProfileManager::library_settings();
  settings.intraprocess_delivery = enabled ? frtps::INTRAPROCESS_FULL : frtps::INTRAPROCESS_OFF;
  frtps::xmlparser::XMLProfileManager::library_settings(settings);
}

const char* transport_name(Transport t) {
  switch (t) {
    case Transport::Default: return "default";
    case Transport::Loopback: return "loopback";
    case Transport::LoopbackShm: return "loopback-shm";
  }
  return "default";
}

Transport parse_transport(const std::string& name) {
  for (Transport t : {Transport::Default, Transport::Loopback, Transport::LoopbackShm}) {
    if (name == transport_name(t)) return t;
  }
  throw_bad_input("transport '" + name + "': expected default, loopback or loopback-shm");
}

// ---- participant -----------------------------------------------------------

struct Participant::Impl {
  ParticipantOptions options;
  int domain = 0;
  int local_id = -1;  // Loopback: the participant id taken from local_ids()
  fdds::DomainParticipant* participant = nullptr;
  fdds::Publisher* publisher = nullptr;
  fdds::Subscriber* subscriber = nullptr;
  std::mutex mutex;  // entity creation and deletion, the topic table
  struct TopicRef {
    fdds::Topic* topic = nullptr;
    std::string type;
    int users = 0;
  };
  std::map<std::string, TopicRef> topics;  // by DDS topic name

  ~Impl() {
    if (participant != nullptr) {
      participant->delete_contained_entities();
      fdds::DomainParticipantFactory::get_instance()->delete_participant(participant);
    }
    if (local_id >= 0) local_ids().release(local_id);
  }

  // The DDS topic for `spec`, created (with its type) on first use. Call with `mutex` held.
  fdds::Topic* acquire_topic(const TopicSpec& spec) {
    const std::string name = dds_topic_name(spec.topic);
    const std::string type = dds_type_name(spec.type);
    auto it = topics.find(name);
    if (it != topics.end()) {
      if (it->second.type != type) {
        throw_bad_input("topic " + spec.topic + " is already in use with type " + ros_type_from_dds(it->second.type) +
                        ", not " + spec.type);
      }
      ++it->second.users;
      return it->second.topic;
    }
    if (participant->find_type(type).empty()) {
      fdds::TypeSupport support(new RawCdrType(type));
      if (support.register_type(participant) != ReturnCode_t::RETCODE_OK) {
        throw_internal("Fast DDS refused to register type " + type);
      }
    }
    fdds::Topic* topic = participant->create_topic(name, type, fdds::TOPIC_QOS_DEFAULT);
    if (topic == nullptr) throw_internal("Fast DDS could not create topic " + name + " of type " + type);
    topics[name] = {topic, type, 1};
    return topic;
  }

  void release_topic(const std::string& name) {
    auto it = topics.find(name);
    if (it == topics.end() || --it->second.users > 0) return;
    participant->delete_topic(it->second.topic);
    topics.erase(it);
  }
};

Participant::Participant(const ParticipantOptions& options) : impl_(std::make_shared<Impl>()) {
  route_fastdds_log();
  impl_->options = options;
  impl_->domain = resolve_domain(options.domain);
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos qos = participant_qos(options);
  if (options.transport != Transport::Default) {
    impl_->local_id = local_ids().acquire(std::max(1, options.max_local_participants));
    qos.wire_protocol().participant_id = impl_->local_id;
  }
  impl_->participant = factory->create_participant(static_cast<fdds::DomainId_t>(impl_->domain), qos);
  if (impl_->participant == nullptr) {
    throw_internal(std::string("Fast DDS could not create a participant on domain ") + std::to_string(impl_->domain) +
                   " with the " + transport_name(options.transport) + " transport");
  }
  impl_->publisher = impl_->participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  impl_->subscriber = impl_->participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (impl_->publisher == nullptr || impl_->subscriber == nullptr) {
    throw_internal("Fast DDS could not create a publisher and a subscriber");
  }
}

Participant::~Participant() = default;

int Participant::domain() const { return impl_->domain; }
Transport Participant::transport() const { return impl_->options.transport; }

std::string Participant::guid_prefix() const {
  const auto& prefix = impl_->participant->guid().guidPrefix;
  std::string hex;
  char buf[3];
  for (auto b : prefix.value) {
    std::snprintf(buf, sizeof(buf), "%02x", static_cast<unsigned>(b));
    hex += buf;
  }
  return hex;
}

void Participant::check_type(const TopicSpec& spec, const char* type) {
  if (io::full_type_name(spec.type) != type) {
    throw_bad_input("topic " + spec.topic + " carries " + spec.type + ": a reader of " + type + " cannot decode it");
  }
}

// ---- writer ----------------------------------------------------------------

struct Writer::Impl {
  std::shared_ptr<Participant::Impl> participant;
  fdds::DataWriter* writer = nullptr;
  TopicSpec spec;
  std::string topic_name;
  std::atomic<uint64_t> written{0};

  ~Impl() {
    std::lock_guard<std::mutex> lock(participant->mutex);
    participant->publisher->delete_datawriter(writer);
    participant->release_topic(topic_name);
  }
};

Writer Participant::create_writer(const TopicSpec& spec) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  fdds::Topic* topic = impl_->acquire_topic(spec);
  fdds::DataWriterQos qos = impl_->publisher->get_default_datawriter_qos();
  apply_qos(spec.qos, spec.qos.depth, &qos);
  qos.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
  // XCDR1 ("plain CDR"), what ROS 2 sends and what the payload header says.
  qos.representation().m_value.clear();
  qos.representation().m_value.push_back(fdds::XCDR_DATA_REPRESENTATION);
  fdds::DataWriter* writer = impl_->publisher->create_datawriter(topic, qos);
  if (writer == nullptr) {
    impl_->release_topic(topic->get_name());
    throw_internal("Fast DDS could not create a writer on " + spec.topic);
  }
  Writer w;
  w.impl_ = std::make_unique<Writer::Impl>();
  w.impl_->participant = impl_;
  w.impl_->writer = writer;
  w.impl_->spec = spec;
  w.impl_->topic_name = topic->get_name();
  return w;
}

Writer::Writer() = default;
Writer::~Writer() = default;
Writer::Writer(Writer&&) noexcept = default;
Writer& Writer::operator=(Writer&&) noexcept = default;

bool Writer::write(const uint8_t* data, size_t size) noexcept {
  if (!impl_ || data == nullptr || size < 4 || size > UINT32_MAX) return false;
  RawMessage m;
  m.data = data;
  m.size = static_cast<uint32_t>(size);
  try {
    if (!impl_->writer->write(&m)) return false;
  } catch (...) {
    return false;
  }
  impl_->written.fetch_add(1, std::memory_order_relaxed);
  return true;
}

int Writer::matched_readers() const noexcept {
  if (!impl_) return 0;
  fdds::PublicationMatchedStatus status;
  if (impl_->writer->get_publication_matched_status(status) != ReturnCode_t::RETCODE_OK) return 0;
  return status.current_count;
}

bool Writer::wait_for_readers(int n, int64_t timeout_ns) const {
  return poll_until(timeout_ns, [&] { return matched_readers() >= n; });
}

bool Writer::wait_for_acknowledgments(int64_t timeout_ns) const {
  if (!impl_) return true;
  const frtps::Duration_t timeout(static_cast<int32_t>(timeout_ns / 1'000'000'000),
                                  static_cast<uint32_t>(timeout_ns % 1'000'000'000));
  return impl_->writer->wait_for_acknowledgments(timeout) == ReturnCode_t::RETCODE_OK;
}

uint64_t Writer::written() const noexcept { return impl_ ? impl_->written.load(std::memory_order_relaxed) : 0; }
const TopicSpec& Writer::spec() const { return impl_->spec; }

// ---- reader ----------------------------------------------------------------

namespace {

class ReaderListener final : public fdds::DataReaderListener {
 public:
  ReaderListener(std::unique_ptr<PayloadCheck> check, SampleCallback callback, const ReaderOptions& options)
      : callback_(std::move(callback)), options_(options), check_(std::move(check)) {}

  void on_data_available(fdds::DataReader* reader) override {
    std::lock_guard<std::mutex> lock(mutex_);
    fdds::SampleInfo info;
    while (reader->take_next_sample(&message_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      handle(info);
    }
  }

  void on_sample_lost(fdds::DataReader*, const fdds::SampleLostStatus& status) override {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    stats_.lost += static_cast<uint64_t>(std::max(0, status.total_count_change));
  }

  ReaderStats stats() const {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    return stats_;
  }

  // Waits for a running callback to return (the reader is being deleted).
  void drain() { std::lock_guard<std::mutex> lock(mutex_); }

 private:
  void handle(const fdds::SampleInfo& info) {
    Sample s;
    s.data = message_.data;
    s.size = message_.size;
    s.wire_size = message_.size;
    s.receive_ns = to_ns(info.reception_timestamp);
    if (s.receive_ns <= 0) s.receive_ns = now_ns();
    s.source_ns = to_ns(info.source_timestamp);
    if (s.size > options_.max_payload) {
      reject(&ReaderStats::oversize, "sample of " + std::to_string(s.size) + " bytes exceeds the limit of " +
                                         std::to_string(options_.max_payload));
      return;
    }
    try {
      s.size = check_received(check_.get(), message_.storage.data(), s.size);
    } catch (const std::exception& e) {
      reject(&ReaderStats::malformed, e.what());
      return;
    }
    // Nothing may be thrown into Fast DDS's receive thread.
    try {
      callback_(s);
    } catch (const std::exception& e) {
      reject(&ReaderStats::callback_errors, std::string("callback: ") + e.what());
      return;
    }
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++stats_.accepted;
  }

  void reject(uint64_t ReaderStats::*counter, const std::string& why) {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    ++(stats_.*counter);
    stats_.last_error = why;
  }

  SampleCallback callback_;
  ReaderOptions options_;
  std::unique_ptr<PayloadCheck> check_;
  RawMessage message_;
  std::mutex mutex_;  // one take loop at a time
  mutable std::mutex stats_mutex_;
  ReaderStats stats_;
};

}  // namespace

struct Reader::Impl {
  std::shared_ptr<Participant::Impl> participant;
  fdds::DataReader* reader = nullptr;
  std::unique_ptr<ReaderListener> listener;
  TopicSpec spec;
  std::string topic_name;

  ~Impl() {
    std::lock_guard<std::mutex> lock(participant->mutex);
    reader->set_listener(nullptr);
    listener->drain();
    participant->subscriber->delete_datareader(reader);
    participant->release_topic(topic_name);
  }
};

Reader Participant::create_reader(const TopicSpec& spec, SampleCallback callback, const ReaderOptions& options) {
  return create_reader_impl(spec, options.validate ? make_payload_check(spec.type) : nullptr, std::move(callback),
                            options);
}

Reader Participant::create_reader_impl(const TopicSpec& spec, std::unique_ptr<PayloadCheck> check,
                                       SampleCallback callback, const ReaderOptions& options) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  fdds::Topic* topic = impl_->acquire_topic(spec);
  auto listener = std::make_unique<ReaderListener>(std::move(check), std::move(callback), options);
  fdds::DataReaderQos qos = impl_->subscriber->get_default_datareader_qos();
  apply_qos(spec.qos, options.depth > 0 ? options.depth : spec.qos.depth, &qos);
  fdds::StatusMask mask = fdds::StatusMask::data_available() << fdds::StatusMask::sample_lost();
  fdds::DataReader* reader = impl_->subscriber->create_datareader(topic, qos, listener.get(), mask);
  if (reader == nullptr) {
    impl_->release_topic(topic->get_name());
    throw_internal("Fast DDS could not create a reader on " + spec.topic);
  }
  Reader r;
  r.impl_ = std::make_unique<Reader::Impl>();
  r.impl_->participant = impl_;
  r.impl_->reader = reader;
  r.impl_->listener = std::move(listener);
  r.impl_->spec = spec;
  r.impl_->topic_name = topic->get_name();
  return r;
}

Reader::Reader() = default;
Reader::~Reader() = default;
Reader::Reader(Reader&&) noexcept = default;
Reader& Reader::operator=(Reader&&) noexcept = default;

ReaderStats Reader::stats() const { return impl_ ? impl_->listener->stats() : ReaderStats{}; }

int Reader::matched_writers() const noexcept {
  if (!impl_) return 0;
  fdds::SubscriptionMatchedStatus status;
  if (impl_->reader->get_subscription_matched_status(status) != ReturnCode_t::RETCODE_OK) return 0;
  return status.current_count;
}

bool Reader::wait_for_writers(int n, int64_t timeout_ns) const {
  return poll_until(timeout_ns, [&] { return matched_writers() >= n; });
}

const TopicSpec& Reader::spec() const { return impl_->spec; }

}  // namespace sensvla::dds
