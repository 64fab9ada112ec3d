// Fast DDS to Fast DDS over the loopback wire (UDPv4 on 127.0.0.1, no
// intra-process shortcut, each test on its own domain): one message on
// every known topic arrives bit-identical, in both byte orders; a 1.5 MB
// cloud crosses fragmented; malformed payloads (truncated, wrong
// encapsulation, absurd counts, oversize) are counted and dropped while the
// good ones around them arrive; a latched /tf_static reaches a late reader;
// domains are isolated; readers come and go under traffic.
#include <gtest/gtest.h>

#include <atomic>
#include <map>
#include <mutex>

#include "dds/participant.h"
#include "dds_test_util.h"
#include "test_util.h"

namespace sensvla::dds {
namespace {

using namespace testing;
using sensvla::testing::error_of;

class DdsWire : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { set_intraprocess_delivery(false); }
};

// Collects what one reader receives.
struct Inbox {
  std::mutex mutex;
  std::vector<std::vector<uint8_t>> payloads;
  std::vector<int64_t> receive_ns;
  std::vector<size_t> wire_sizes;
  SampleCallback callback() {
    return [this](const Sample& s) {
      std::lock_guard<std::mutex> lock(mutex);
      payloads.emplace_back(s.data, s.data + s.size);
      receive_ns.push_back(s.receive_ns);
      wire_sizes.push_back(s.wire_size);
    };
  }
  size_t size() {
    std::lock_guard<std::mutex> lock(mutex);
    return payloads.size();
  }
  std::vector<uint8_t> at(size_t i) {
    std::lock_guard<std::mutex> lock(mutex);
    return payloads.at(i);
  }
};

// Publishes `payload` every 20 ms until `inbox` has something (a best-effort
// sample written before the reader has matched the writer is not delivered),
// for at most 10 s.
bool publish_until_received(Writer& w, const std::vector<uint8_t>& payload, Inbox& inbox) {
  return eventually(
      [&] {
        if (inbox.size() > 0) return true;
        EXPECT_TRUE(w.write(payload));
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        return inbox.size() > 0;
      },
      10);
}

void round_trip_every_topic(int domain, bool big_endian, Transport transport = Transport::Loopback) {
  ParticipantOptions po = loopback(domain, "pub"), so = loopback(domain, "sub");
  po.transport = so.transport = transport;
  Participant pub(po), sub(so);
  const auto payloads = one_per_known_topic(21, big_endian);
  std::vector<std::unique_ptr<Inbox>> inboxes;
  std::vector<Reader> readers;
  std::vector<Writer> writers;
  for (const auto& p : payloads) {
    inboxes.push_back(std::make_unique<Inbox>());
    readers.push_back(sub.create_reader(p.spec, inboxes.back()->callback()));
    writers.push_back(pub.create_writer(p.spec));
  }
  for (size_t i = 0; i < payloads.size(); ++i) {
    ASSERT_TRUE(writers[i].wait_for_readers(1, 10'000'000'000)) << payloads[i].spec.topic;
    ASSERT_TRUE(readers[i].wait_for_writers(1, 10'000'000'000)) << payloads[i].spec.topic;
  }
  for (size_t i = 0; i < payloads.size(); ++i) {
    const auto& p = payloads[i];
    ASSERT_TRUE(publish_until_received(writers[i], p.cdr, *inboxes[i])) << p.spec.topic;
    EXPECT_EQ(inboxes[i]->at(0), p.cdr) << p.spec.topic << " (" << p.spec.type << ") not bit-identical";
    // The wire carried it padded to 4 bytes (Fast DDS pads with zeros, options left 0).
    EXPECT_EQ(inboxes[i]->wire_sizes.at(0), (p.cdr.size() + 3) / 4 * 4) << p.spec.topic;
    const ReaderStats st = readers[i].stats();
    EXPECT_EQ(st.malformed, 0u) << st.last_error;
    EXPECT_GE(st.accepted, 1u);
  }
  EXPECT_EQ(pub.domain(), domain);
}

TEST_F(DdsWire, EveryKnownTopicRoundTripsBitIdentical) { round_trip_every_topic(domains::kRoundTrip, false); }
TEST_F(DdsWire, BigEndianPayloadsPassUnchanged) { round_trip_every_topic(domains::kBigEndian, true); }
TEST_F(DdsWire, SharedMemoryTransportRoundTrips) {
  round_trip_every_topic(domains::kSharedMemory, false, Transport::LoopbackShm);
}

TEST_F(DdsWire, LidarSweepCrossesFragmented) {
  Participant pub(loopback(domains::kBigCloud)), sub(loopback(domains::kBigCloud));
  const TopicSpec spec = topic_spec("/sensors/lidar_front/points");
  io::testing::RandomMessages r(4);
  // 65,536 points of 24 bytes: the paper preset's sweep, ~1.5 MB, 25 UDP fragments.
  std::vector<std::vector<uint8_t>> sweeps;
  for (int i = 0; i < 5; ++i) {
    auto c = r.cloud(65'536);
    c.header.stamp.sec = i;
    sweeps.push_back(io::encode(c));
  }
  Inbox inbox;
  Reader reader = sub.create_reader(spec, inbox.callback());
  Writer writer = pub.create_writer(spec);
  ASSERT_TRUE(writer.wait_for_readers(1, 10'000'000'000));
  ASSERT_TRUE(reader.wait_for_writers(1, 10'000'000'000));
  ASSERT_TRUE(publish_until_received(writer, sweeps[0], inbox));
  const size_t before = inbox.size();
  for (size_t i = 1; i < sweeps.size(); ++i) {
    ASSERT_TRUE(writer.write(sweeps[i]));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // 10 Hz
  }
  ASSERT_TRUE(eventually([&] { return inbox.size() >= before + sweeps.size() - 1; }, 5))
      << inbox.size() - before << " of " << sweeps.size() - 1 << " sweeps arrived";
  for (size_t i = 1; i < sweeps.size(); ++i) EXPECT_EQ(inbox.at(before + i - 1), sweeps[i]) << i;
}

// Malformed payloads interleaved with good ones on a best-effort topic.
TEST_F(DdsWire, MalformedPayloadsAreCountedAndDropped) {
  Participant pub(loopback(domains::kMalformed)), sub(loopback(domains::kMalformed));
  const TopicSpec spec = topic_spec("/sensors/imu_cab");
  Inbox inbox;
  ReaderOptions ro;
  ro.max_payload = 4096;
  Reader reader = sub.create_reader(spec, inbox.callback(), ro);
  Writer writer = pub.create_writer(spec);
  ASSERT_TRUE(writer.wait_for_readers(1, 10'000'000'000));
  ASSERT_TRUE(reader.wait_for_writers(1, 10'000'000'000));
  io::testing::RandomMessages r(8);
  const auto first = io::encode(r.imu());
  ASSERT_TRUE(publish_until_received(writer, first, inbox));
  const size_t before = inbox.size();

  std::vector<std::vector<uint8_t>> bad;
  const auto good = io::encode(r.imu());
  bad.push_back({good.begin(), good.begin() + 40});                 // truncated
  // Five bytes short: more than the wire's padding can hide (a payload cut
  // by 1-3 bytes and zero-padded by the transport is indistinguishable from
  // a message ending in zero bytes).
  bad.push_back({good.begin(), good.end() - 5});
  auto xcdr2 = good;
  xcdr2[1] = 0x07;                                                  // XCDR2 encapsulation
  bad.push_back(xcdr2);
  auto pl = good;
  pl[1] = 0x03;                                                     // parameter list
  bad.push_back(pl);
  auto frame = good;
  frame[12] = 0xff, frame[13] = 0xff, frame[14] = 0xff, frame[15] = 0x7f;  // frame_id length 2^31 - 1
  bad.push_back(frame);
  bad.push_back(std::vector<uint8_t>(8192, 0));                     // over max_payload
  bad[5][1] = 1;
  std::vector<std::vector<uint8_t>> goods;
  for (size_t i = 0; i < bad.size(); ++i) goods.push_back(io::encode(r.imu()));
  for (size_t i = 0; i < bad.size(); ++i) {
    ASSERT_TRUE(writer.write(bad[i]));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    ASSERT_TRUE(writer.write(goods[i]));
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(eventually([&] { return inbox.size() >= before + goods.size(); }, 5));
  ASSERT_TRUE(eventually([&] { return reader.stats().malformed + reader.stats().oversize >= bad.size(); }, 5));
  for (size_t i = 0; i < goods.size(); ++i) EXPECT_EQ(inbox.at(before + i), goods[i]) << i;
  const ReaderStats st = reader.stats();
  EXPECT_EQ(st.malformed, bad.size() - 1);
  EXPECT_EQ(st.oversize, 1u);
  EXPECT_EQ(st.accepted, inbox.size());
  EXPECT_EQ(st.lost, 0u);
  EXPECT_EQ(inbox.size(), before + goods.size());
}

TEST_F(DdsWire, TypedReaderDecodesAndDropsWhatDoesNotDecode) {
  Participant pub(loopback(domains::kTypedMalformed)), sub(loopback(domains::kTypedMalformed));
  const TopicSpec spec = topic_spec("/vehicle/command");
  std::mutex mutex;
  std::vector<io::msg::LoaderCommand> got;
  Reader reader = sub.create_reader<io::msg::LoaderCommand>(spec, [&](const io::msg::LoaderCommand& c, const Sample&) {
    std::lock_guard<std::mutex> lock(mutex);
    got.push_back(c);
  });
  Writer writer = pub.create_writer(spec);
  ASSERT_TRUE(writer.wait_for_readers(1, 10'000'000'000));
  ASSERT_TRUE(reader.wait_for_writers(1, 10'000'000'000));
  io::msg::LoaderCommand c;
  c.header.frame_id = "base_link";
  c.header.stamp = {12, 345};
  c.vx = 1.5, c.articulation = -0.25, c.boom_rate = 0.125, c.bucket_rate = -0.5;
  auto bytes = io::encode(c);
  std::vector<uint8_t> cut(bytes.begin(), bytes.end() - 8);
  ASSERT_TRUE(writer.write(cut));
  ASSERT_TRUE(writer.write_message(c));
  ASSERT_TRUE(eventually([&] {
    std::lock_guard<std::mutex> lock(mutex);
    return !got.empty();
  }));
  {
    std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(io::encode(got[0]), bytes);
    EXPECT_EQ(got[0].vx, 1.5);
    EXPECT_EQ(got[0].header.frame_id, "base_link");
  }
  ASSERT_TRUE(eventually([&] { return reader.stats().malformed == 1; }));
  EXPECT_NE(reader.stats().last_error.find("field 'bucket_rate'"), std::string::npos) << reader.stats().last_error;
  // A typed reader on a topic of another type is refused up front.
  EXPECT_EQ(error_of([&] {
              sub.create_reader<io::msg::Imu>(spec, [](const io::msg::Imu&, const Sample&) {});
            }),
            "topic /vehicle/command carries sensvla_msgs/msg/LoaderCommand: a reader of sensor_msgs/msg/Imu cannot "
            "decode it");
}

TEST_F(DdsWire, CallbackExceptionsStayOutOfFastDds) {
  Participant pub(loopback(domains::kCallbackThrows)), sub(loopback(domains::kCallbackThrows));
  const TopicSpec spec = topic_spec("/task/prompt");
  std::atomic<int> calls{0};
  Reader reader = sub.create_reader(spec, [&](const Sample&) {
    ++calls;
    throw std::runtime_error("consumer broke");
  });
  Writer writer = pub.create_writer(spec);
  ASSERT_TRUE(writer.wait_for_readers(1, 10'000'000'000));
  ASSERT_TRUE(writer.write_message(io::msg::String{"load the truck"}));
  ASSERT_TRUE(eventually([&] { return reader.stats().callback_errors == 1; }));
  EXPECT_EQ(reader.stats().accepted, 0u);
  EXPECT_EQ(reader.stats().last_error, "callback: consumer broke");
  EXPECT_EQ(calls.load(), 1);
}

TEST_F(DdsWire, LatchedTfStaticReachesALateReader) {
  Participant pub(loopback(domains::kLatched)), sub(loopback(domains::kLatched));
  const TopicSpec spec = topic_spec("/tf_static");
  io::testing::RandomMessages r(6);
  const auto tf = io::encode(r.tf());
  Writer writer = pub.create_writer(spec);
  ASSERT_TRUE(writer.write(tf));  // nobody listens yet
  Inbox inbox;
  Reader reader = sub.create_reader(spec, inbox.callback());
  ASSERT_TRUE(eventually([&] { return inbox.size() == 1; }, 10));
  EXPECT_EQ(inbox.at(0), tf);
  EXPECT_TRUE(writer.wait_for_acknowledgments(2'000'000'000));
}

TEST_F(DdsWire, DomainsAreIsolated) {
  Participant a(loopback(domains::kIsolationA)), b(loopback(domains::kIsolationB)),
      a2(loopback(domains::kIsolationA));
  const TopicSpec spec = topic_spec("/runtime/status");
  Inbox in_b, in_a;
  Reader rb = b.create_reader(spec, in_b.callback());
  Reader ra = a2.create_reader(spec, in_a.callback());
  Writer w = a.create_writer(spec);
  ASSERT_TRUE(w.wait_for_readers(1, 10'000'000'000));
  testing::RandomRuntimeMessages r(2);
  ASSERT_TRUE(w.write_message(r.diagnostics()));
  ASSERT_TRUE(eventually([&] { return in_a.size() == 1; }));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(in_b.size(), 0u);
  EXPECT_EQ(w.matched_readers(), 1);
  EXPECT_EQ(rb.matched_writers(), 0);
}

TEST_F(DdsWire, ReadersComeAndGoUnderTraffic) {
  Participant pub(loopback(domains::kLifetimes)), sub(loopback(domains::kLifetimes));
  const TopicSpec spec = topic_spec("/sensors/imu_front");
  Writer writer = pub.create_writer(spec);
  std::atomic<bool> run{true};
  io::testing::RandomMessages r(1);
  const auto imu = io::encode(r.imu());
  std::thread producer([&] {
    while (run) {
      (void)writer.write(imu);
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  });
  for (int i = 0; i < 10; ++i) {
    auto inbox = std::make_unique<Inbox>();
    {
      Reader reader = sub.create_reader(spec, inbox->callback());
      eventually([&] { return inbox->size() > 3; }, 5);
    }  // destroyed while samples arrive; its callback is done before the inbox goes
    inbox.reset();
  }
  run = false;
  producer.join();
  // A topic used with two types on one participant is refused.
  Writer keep = sub.create_writer(spec);
  EXPECT_EQ(error_of([&] { sub.create_writer({spec.topic, "std_msgs/msg/String", kSensorQos}); }),
            "topic /sensors/imu_front is already in use with type sensor_msgs/msg/Imu, not std_msgs/msg/String");
}

TEST_F(DdsWire, TransportNames) {
  EXPECT_EQ(parse_transport("loopback"), Transport::Loopback);
  EXPECT_EQ(parse_transport("loopback-shm"), Transport::LoopbackShm);
  EXPECT_EQ(parse_transport("default"), Transport::Default);
  EXPECT_EQ(error_of([] { parse_transport("tcp"); }), "transport 'tcp': expected default, loopback or loopback-shm");
  EXPECT_EQ(error_of([] {
              ParticipantOptions o;
              o.domain = 500;
              Participant p(o);
            }),
            "DDS domain 500: expected 0..232");
}

}  // namespace
}  // namespace sensvla::dds
