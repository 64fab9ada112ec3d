// Interop with an independent DDS implementation: Eclipse Cyclone DDS (C)
// with the ROS 2 types declared in ros2_types.idl (from the ROS 2
// interface packages, compiled by idlc), on the same loopback domain as our
// Fast DDS participant.
//
//  - Cyclone publishes one message on every known topic; our readers get
//    payloads bit-identical to io::encode() of the same message.
//  - We publish one message on every known topic; Cyclone's readers decode
//    them, with its own generated code, into the same field values.
//  - Cyclone subscribes to rt/vehicle/command and receives our 25 Hz
//    LoaderCommands, field for field, in order.
//  - A 100 Hz IMU stream from Cyclone arrives in order and bit-identical.
#include <gtest/gtest.h>

#include <functional>
#include <map>
#include <mutex>
#include <optional>

#include "cyclone_peer.h"
#include "dds/participant.h"
#include "dds_test_util.h"

namespace sensvla::dds {
namespace {

using namespace testing;

// One topic's message, with the Cyclone-side operations on it.
struct Case {
  TopicSpec spec;
  std::vector<uint8_t> cdr;  // io::encode(message), our bytes
  std::function<dds_entity_t(CyclonePeer&)> writer, reader;
  std::function<dds_return_t(dds_entity_t)> write;  // Cyclone writes the message (its own serialiser)
  // Cyclone takes one sample (its own deserialiser) and returns our encoding
  // of the fields it decoded, or nothing when none is there.
  std::function<std::optional<std::vector<uint8_t>>(dds_entity_t)> take;
};

template <class T>
Case make_case(const TopicSpec& spec, T message) {
  using C = typename CType<T>::type;
  auto m = std::make_shared<T>(std::move(message));
  Case c;
  c.spec = spec;
  c.cdr = io::encode(*m);
  c.writer = [spec](CyclonePeer& p) { return p.writer(spec, CType<T>::desc()); };
  c.reader = [spec](CyclonePeer& p) { return p.reader(spec, CType<T>::desc()); };
  c.write = [m](dds_entity_t w) {
    Arena arena;
    C sample{};
    to_c(*m, &sample, arena);
    return dds_write(w, &sample);
  };
  c.take = [](dds_entity_t r) -> std::optional<std::vector<uint8_t>> {
    void* samples[1] = {nullptr};
    dds_sample_info_t info[1];
    const int n = dds_take(r, samples, info, 1, 1);
    if (n <= 0) return std::nullopt;
    std::optional<std::vector<uint8_t>> out;
    if (info[0].valid_data) out = io::encode(from_c(*static_cast<const C*>(samples[0])));
    dds_return_loan(r, samples, n);
    return out;
  };
  return c;
}

std::vector<Case> cases(uint32_t seed) {
  RandomRuntimeMessages r(seed);
  std::vector<Case> out;
  for (const TopicSpec& t : known_topics()) {
    const std::string& type = t.type;
    if (type == "sensor_msgs/msg/PointCloud2") out.push_back(make_case(t, r.cloud()));
    else if (type == "sensor_msgs/msg/CompressedImage") out.push_back(make_case(t, r.compressed_image()));
    else if (type == "sensor_msgs/msg/Image") out.push_back(make_case(t, r.image()));
    else if (type == "sensor_msgs/msg/CameraInfo") out.push_back(make_case(t, r.camera_info()));
    else if (type == "sensor_msgs/msg/Imu") out.push_back(make_case(t, r.imu()));
    else if (type == "nav_msgs/msg/Odometry") out.push_back(make_case(t, r.odom()));
    else if (type == "sensor_msgs/msg/JointState") out.push_back(make_case(t, r.joints()));
    else if (type == "sensvla_msgs/msg/LoaderCommand") out.push_back(make_case(t, r.command()));
    else if (type == "tf2_msgs/msg/TFMessage") out.push_back(make_case(t, r.tf()));
    else if (type == "std_msgs/msg/String") out.push_back(make_case(t, r.string()));
    else if (type == "diagnostic_msgs/msg/DiagnosticArray") out.push_back(make_case(t, r.diagnostics()));
    else if (type == "nav_msgs/msg/Path") out.push_back(make_case(t, r.path()));
    else ADD_FAILURE() << "no case for " << type;
  }
  return out;
}

class CycloneInterop : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { set_intraprocess_delivery(false); }
};

struct Inbox {
  std::mutex mutex;
  std::vector<std::vector<uint8_t>> payloads;
  size_t size() {
    std::lock_guard<std::mutex> lock(mutex);
    return payloads.size();
  }
};

TEST_F(CycloneInterop, CyclonePublishesEveryTypeWeReceiveBitIdentical) {
  CyclonePeer peer(domains::kCycloneToUs);
  ASSERT_TRUE(peer.ok());
  Participant us(loopback(domains::kCycloneToUs));
  auto all = cases(31);
  std::vector<std::unique_ptr<Inbox>> inboxes;
  std::vector<Reader> readers;
  std::vector<dds_entity_t> writers;
  for (auto& c : all) {
    inboxes.push_back(std::make_unique<Inbox>());
    Inbox* inbox = inboxes.back().get();
    readers.push_back(us.create_reader(c.spec, [inbox](const Sample& s) {
      std::lock_guard<std::mutex> lock(inbox->mutex);
      inbox->payloads.emplace_back(s.data, s.data + s.size);
    }));
    writers.push_back(c.writer(peer));
    ASSERT_GT(writers.back(), 0) << c.spec.topic;
  }
  for (size_t i = 0; i < all.size(); ++i) {
    ASSERT_TRUE(readers[i].wait_for_writers(1, 15'000'000'000)) << all[i].spec.topic << ": Cyclone's writer not matched";
    ASSERT_TRUE(eventually([&] { return CyclonePeer::matched_readers(writers[i]) >= 1; }, 15))
        << all[i].spec.topic << ": our reader not matched by Cyclone";
  }
  // Best-effort samples sent before both sides matched are not delivered:
  // repeat until each topic has one.
  ASSERT_TRUE(eventually(
      [&] {
        bool done = true;
        for (size_t i = 0; i < all.size(); ++i) {
          if (inboxes[i]->size() > 0) continue;
          done = false;
          EXPECT_EQ(all[i].write(writers[i]), DDS_RETCODE_OK);
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        return done;
      },
      15));
  for (size_t i = 0; i < all.size(); ++i) {
    std::lock_guard<std::mutex> lock(inboxes[i]->mutex);
    EXPECT_EQ(inboxes[i]->payloads[0], all[i].cdr) << all[i].spec.topic << " (" << all[i].spec.type
                                                     << "): Cyclone's bytes differ from ours";
    EXPECT_EQ(readers[i].stats().malformed, 0u) << readers[i].stats().last_error;
  }
}

TEST_F(CycloneInterop, WePublishEveryTypeCycloneDecodesTheSameFields) {
  CyclonePeer peer(domains::kUsToCyclone);
  ASSERT_TRUE(peer.ok());
  Participant us(loopback(domains::kUsToCyclone));
  auto all = cases(32);
  std::vector<Writer> writers;
  std::vector<dds_entity_t> readers;
  for (auto& c : all) {
    writers.push_back(us.create_writer(c.spec));
    readers.push_back(c.reader(peer));
    ASSERT_GT(readers.back(), 0) << c.spec.topic;
  }
  for (size_t i = 0; i < all.size(); ++i) {
    ASSERT_TRUE(writers[i].wait_for_readers(1, 15'000'000'000)) << all[i].spec.topic;
    ASSERT_TRUE(eventually([&] { return CyclonePeer::matched_writers(readers[i]) >= 1; }, 15)) << all[i].spec.topic;
  }
  std::vector<std::optional<std::vector<uint8_t>>> got(all.size());
  ASSERT_TRUE(eventually(
      [&] {
        bool done = true;
        for (size_t i = 0; i < all.size(); ++i) {
          if (got[i]) continue;
          got[i] = all[i].take(readers[i]);
          if (got[i]) continue;
          done = false;
          EXPECT_TRUE(writers[i].write(all[i].cdr));
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
        return done;
      },
      15));
  for (size_t i = 0; i < all.size(); ++i) {
    EXPECT_EQ(*got[i], all[i].cdr) << all[i].spec.topic << " (" << all[i].spec.type
                                   << "): Cyclone decoded other field values";
  }
}

TEST_F(CycloneInterop, CycloneReceivesOurLoaderCommands) {
  CyclonePeer peer(domains::kCommands);
  ASSERT_TRUE(peer.ok());
  Participant us(loopback(domains::kCommands));
  const TopicSpec spec = topic_spec("/vehicle/command");
  Writer writer = us.create_writer(spec);
  const dds_entity_t reader = peer.reader(spec, CType<io::msg::LoaderCommand>::desc(), 64);
  ASSERT_GT(reader, 0);
  ASSERT_TRUE(writer.wait_for_readers(1, 15'000'000'000));
  ASSERT_TRUE(eventually([&] { return CyclonePeer::matched_writers(reader) >= 1; }, 15));
  // One second of 25 Hz commands, as the node sends them.
  std::vector<io::msg::LoaderCommand> sent;
  for (int k = 0; k < 25; ++k) {
    io::msg::LoaderCommand c;
    c.header.stamp = {1'700'000'000 + k / 25, static_cast<uint32_t>(k % 25) * 40'000'000u};
    c.header.frame_id = "base_link";
    c.vx = 0.1 * k - 1.0;
    c.articulation = -0.7 + 0.05 * k;
    c.boom_rate = 0.35 * (k % 2 ? 1 : -1);
    c.bucket_rate = 0.8 / (k + 1);
    sent.push_back(c);
    ASSERT_TRUE(writer.write_message(c));
    std::this_thread::sleep_for(std::chrono::milliseconds(40));
  }
  EXPECT_TRUE(writer.wait_for_acknowledgments(5'000'000'000));
  std::vector<io::msg::LoaderCommand> got;
  eventually(
      [&] {
        void* samples[16] = {nullptr};
        dds_sample_info_t info[16];
        const int n = dds_take(reader, samples, info, 16, 16);
        for (int i = 0; i < n; ++i) {
          if (info[i].valid_data) got.push_back(from_c(*static_cast<const sensvla_msgs_msg_dds__LoaderCommand_*>(samples[i])));
        }
        if (n > 0) dds_return_loan(reader, samples, n);
        return got.size() >= sent.size();
      },
      5);
  // Reliable on loopback: every command, in order, each field exact.
  ASSERT_EQ(got.size(), sent.size());
  for (size_t k = 0; k < sent.size(); ++k) {
    EXPECT_EQ(got[k].header.stamp.sec, sent[k].header.stamp.sec) << k;
    EXPECT_EQ(got[k].header.stamp.nanosec, sent[k].header.stamp.nanosec) << k;
    EXPECT_EQ(got[k].header.frame_id, "base_link") << k;
    EXPECT_EQ(got[k].vx, sent[k].vx) << k;
    EXPECT_EQ(got[k].articulation, sent[k].articulation) << k;
    EXPECT_EQ(got[k].boom_rate, sent[k].boom_rate) << k;
    EXPECT_EQ(got[k].bucket_rate, sent[k].bucket_rate) << k;
  }
}

TEST_F(CycloneInterop, CycloneImuStreamArrivesInOrderBitIdentical) {
  CyclonePeer peer(domains::kCycloneStream);
  ASSERT_TRUE(peer.ok());
  Participant us(loopback(domains::kCycloneStream));
  const TopicSpec spec = topic_spec("/sensors/imu_cab");
  std::mutex mutex;
  std::vector<std::vector<uint8_t>> got;
  std::vector<int64_t> stamps;
  Reader reader = us.create_reader<io::msg::Imu>(spec, [&](const io::msg::Imu& m, const Sample& s) {
    std::lock_guard<std::mutex> lock(mutex);
    got.emplace_back(s.data, s.data + s.size);
    stamps.push_back(static_cast<int64_t>(io::time_to_ns(m.header.stamp)));
  });
  const dds_entity_t writer = peer.writer(spec, CType<io::msg::Imu>::desc());
  ASSERT_TRUE(reader.wait_for_writers(1, 15'000'000'000));
  ASSERT_TRUE(eventually([&] { return CyclonePeer::matched_readers(writer) >= 1; }, 15));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // both sides matched: nothing is dropped at the start
  io::testing::RandomMessages r(12);
  std::map<int64_t, std::vector<uint8_t>> sent;  // by stamp
  for (int k = 0; k < 100; ++k) {
    io::msg::Imu imu = r.imu();
    imu.header.frame_id = "imu_cab";
    imu.header.stamp = io::time_from_ns(1'700'000'000'000'000'000ull + k * 10'000'000ull);
    sent[static_cast<int64_t>(io::time_to_ns(imu.header.stamp))] = io::encode(imu);
    Arena arena;
    sensor_msgs_msg_dds__Imu_ c{};
    to_c(imu, &c, arena);
    ASSERT_EQ(dds_write(writer, &c), DDS_RETCODE_OK);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  eventually([&] {
    std::lock_guard<std::mutex> lock(mutex);
    return got.size() >= sent.size();
  }, 3);
  std::lock_guard<std::mutex> lock(mutex);
  // Best-effort on an idle loopback: all 100 expected; allow two lost to a
  // loaded machine's receive thread, never a reordering or a changed byte.
  EXPECT_GE(got.size(), sent.size() - 2);
  for (size_t i = 0; i < got.size(); ++i) {
    ASSERT_TRUE(sent.count(stamps[i])) << stamps[i];
    EXPECT_EQ(got[i], sent[stamps[i]]) << i;
    if (i > 0) {
      EXPECT_GT(stamps[i], stamps[i - 1]);
    }
  }
  EXPECT_EQ(reader.stats().malformed, 0u);
}

}  // namespace
}  // namespace sensvla::dds
