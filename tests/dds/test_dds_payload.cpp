// No wire: ROS 2 name mangling, the domain id, the topic table and its QoS,
// and the payload check that guards every reader, fuzzed with the CDR
// fuzzer's corpus (every truncation, wrong encapsulations, absurd counts,
// bit flips, every payload against every type), plus the header restamp.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <random>

#include "dds/payload.h"
#include "dds/topics.h"
#include "dds_test_util.h"
#include "io/msg_definitions.h"
#include "io/runtime_messages.h"
#include "test_util.h"

namespace sensvla::dds {
namespace {

using sensvla::testing::error_of;
using sensvla::testing::read_bytes;
using sensvla::testing::source_path;

TEST(DdsNames, RosTopicAndTypeMangling) {
  EXPECT_EQ(dds_topic_name("/vehicle/command"), "rt/vehicle/command");
  EXPECT_EQ(dds_topic_name("/tf_static"), "rt/tf_static");
  EXPECT_EQ(dds_type_name("sensor_msgs/msg/PointCloud2"), "sensor_msgs::msg::dds_::PointCloud2_");
  EXPECT_EQ(dds_type_name("sensvla_msgs/LoaderCommand"), "sensvla_msgs::msg::dds_::LoaderCommand_");
  EXPECT_EQ(ros_type_from_dds("diagnostic_msgs::msg::dds_::DiagnosticArray_"), "diagnostic_msgs/msg/DiagnosticArray");
  EXPECT_EQ(ros_type_from_dds("Imu"), "");
  EXPECT_EQ(ros_type_from_dds("a::b::msg::dds_::T_"), "");
  for (const char* bad : {"", "/", "vehicle/command", "/vehicle/", "//x", "/a b", "/1abc", "/a/-b"}) {
    EXPECT_NE(error_of([&] { dds_topic_name(bad); }).find("expected an absolute ROS 2 topic name"), std::string::npos)
        << bad;
  }
  for (const char* bad : {"", "Imu", "sensor_msgs/msg/", "a/b/c/d", "sensor msgs/Imu"}) {
    EXPECT_NE(error_of([&] { dds_type_name(bad); }).find("expected pkg/msg/Type"), std::string::npos) << bad;
  }
}

TEST(DdsNames, DomainFromEnvironmentAndOptions) {
  const char* saved = std::getenv("ROS_DOMAIN_ID");
  const std::string keep = saved ? saved : "";
  unsetenv("ROS_DOMAIN_ID");
  EXPECT_EQ(domain_from_environment(), 0);
  setenv("ROS_DOMAIN_ID", "", 1);
  EXPECT_EQ(domain_from_environment(), 0);
  setenv("ROS_DOMAIN_ID", "42", 1);
  EXPECT_EQ(domain_from_environment(), 42);
  EXPECT_EQ(resolve_domain(-1), 42);
  EXPECT_EQ(resolve_domain(7), 7);
  for (const char* bad : {"abc", "-1", "233", "4x"}) {
    setenv("ROS_DOMAIN_ID", bad, 1);
    EXPECT_EQ(error_of([] { domain_from_environment(); }),
              std::string("ROS_DOMAIN_ID='") + bad + "': expected an integer 0..232");
  }
  EXPECT_EQ(error_of([] { resolve_domain(233); }), "DDS domain 233: expected 0..232");
  if (saved) setenv("ROS_DOMAIN_ID", keep.c_str(), 1); else unsetenv("ROS_DOMAIN_ID");
}

TEST(DdsTopics, SpecQosClasses) {
  // SPEC §11: sensors best-effort keep-last 5 volatile; the command reliable
  // keep-last 1; the status reliable keep-last 10; /tf_static reliable transient-local.
  for (const char* sensor : {"/sensors/lidar_front/points", "/sensors/lidar_rear/points",
                             "/sensors/camera_front/image/compressed", "/sensors/camera_rear/image/compressed",
                             "/sensors/imu_front", "/sensors/imu_rear", "/sensors/imu_cab", "/vehicle/odom",
                             "/vehicle/joints", "/sensors/camera_front/camera_info"}) {
    ASSERT_NE(find_known_topic(sensor), nullptr) << sensor;
    EXPECT_EQ(find_known_topic(sensor)->qos, (Qos{Reliability::BestEffort, Durability::Volatile, 5})) << sensor;
  }
  EXPECT_EQ(find_known_topic("/vehicle/command")->qos, (Qos{Reliability::Reliable, Durability::Volatile, 1}));
  EXPECT_EQ(find_known_topic("/runtime/status")->qos, (Qos{Reliability::Reliable, Durability::Volatile, 10}));
  EXPECT_EQ(find_known_topic("/tf_static")->qos.reliability, Reliability::Reliable);
  EXPECT_EQ(find_known_topic("/tf_static")->qos.durability, Durability::TransientLocal);
  EXPECT_EQ(find_known_topic("/runtime/status")->type, "diagnostic_msgs/msg/DiagnosticArray");
  EXPECT_EQ(find_known_topic("/policy/path")->type, "nav_msgs/msg/Path");
  EXPECT_EQ(to_string(kSensorQos), "best_effort/volatile/5");
}

TEST(DdsTopics, EveryKnownTopicHasACodecAndASchema) {
  for (const auto& t : known_topics()) {
    EXPECT_TRUE(has_codec(t.type)) << t.type;
    EXPECT_FALSE(io::ros2msg_schema(t.type).empty()) << t.type;
    EXPECT_NO_THROW(dds_topic_name(t.topic));
  }
}

TEST(DdsTopics, TopicSpecAndTopicLists) {
  EXPECT_EQ(topic_spec("/vehicle/odom").type, "nav_msgs/msg/Odometry");
  EXPECT_EQ(topic_spec("/vehicle/odom", "nav_msgs/Odometry").type, "nav_msgs/msg/Odometry");
  EXPECT_EQ(error_of([] { topic_spec("/vehicle/odom", "std_msgs/msg/String"); }),
            "topic /vehicle/odom carries nav_msgs/msg/Odometry (SPEC 2), not std_msgs/msg/String");
  EXPECT_EQ(error_of([] { topic_spec("/my/topic"); }),
            "topic /my/topic is not a SPEC topic: give its type as /my/topic=pkg/msg/Type");
  const TopicSpec other = topic_spec("/my/topic", "std_msgs/String");
  EXPECT_EQ(other.type, "std_msgs/msg/String");
  EXPECT_EQ(other.qos, kSensorQos);
  EXPECT_TRUE(is_node_output("/vehicle/command"));
  EXPECT_FALSE(is_node_output("/vehicle/odom"));
}

// ---- the payload check, fuzzed with the fuzz_cdr corpus ---------------------

// The fuzzer's selector: byte 0 % 13 picks the type, the rest is the message.
const char* kFuzzTypes[13] = {"builtin_interfaces/msg/Time",  "std_msgs/msg/Header",
                              "std_msgs/msg/String",          "sensor_msgs/msg/PointCloud2",
                              "sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/Image",
                              "sensor_msgs/msg/CameraInfo",   "sensor_msgs/msg/Imu",
                              "sensor_msgs/msg/JointState",   "nav_msgs/msg/Odometry",
                              "geometry_msgs/msg/TransformStamped", "tf2_msgs/msg/TFMessage",
                              "sensvla_msgs/msg/LoaderCommand"};

struct CorpusEntry {
  std::string name, type;
  std::vector<uint8_t> payload;
};

std::vector<CorpusEntry> corpus() {
  std::vector<CorpusEntry> out;
  for (const auto& f : std::filesystem::directory_iterator(source_path("fuzz/corpus/fuzz_cdr"))) {
    const std::string bytes = read_bytes(f.path().string());
    if (bytes.size() < 2) continue;
    out.push_back({f.path().filename().string(), kFuzzTypes[static_cast<uint8_t>(bytes[0]) % 13],
                   std::vector<uint8_t>(bytes.begin() + 1, bytes.end())});
  }
  return out;
}

// True when the check accepts; a failure must be a sensvla::Error (anything
// else, or a crash, fails the test).
bool accepts(PayloadCheck& check, const std::vector<uint8_t>& p, size_t size) {
  try {
    check.check(p.data(), size);
    return true;
  } catch (const Error&) {
    return false;
  }
}

TEST(DdsPayloadCheck, CorpusIsAcceptedAndEveryTruncationRejected) {
  const auto entries = corpus();
  ASSERT_GE(entries.size(), 20u) << "fuzz/corpus/fuzz_cdr missing?";
  for (const auto& e : entries) {
    auto check = make_payload_check(e.type);
    ASSERT_TRUE(check->full()) << e.type;
    ASSERT_TRUE(accepts(*check, e.payload, e.payload.size())) << e.name;
    // Every strict prefix of the payload is truncated CDR.
    for (size_t k = 0; k < e.payload.size(); ++k) {
      EXPECT_FALSE(accepts(*check, e.payload, k)) << e.name << " cut at " << k;
    }
  }
}

TEST(DdsPayloadCheck, WrongEncapsulationsAreRejected) {
  for (const auto& e : corpus()) {
    auto check = make_payload_check(e.type);
    // PL_CDR BE/LE, XCDR2 kinds (PLAIN_CDR2, D_CDR2, PL_CDR2 in both orders), garbage.
    for (auto [b0, b1] : std::vector<std::pair<uint8_t, uint8_t>>{
             {0, 2}, {0, 3}, {0, 6}, {0, 7}, {0, 8}, {0, 9}, {0, 10}, {0, 11}, {1, 0}, {1, 1}, {0xff, 0xff}}) {
      auto p = e.payload;
      p[0] = b0, p[1] = b1;
      const std::string err = error_of([&] { check->check(p.data(), p.size()); });
      EXPECT_NE(err.find("encapsulation"), std::string::npos) << e.name << ": " << err;
    }
  }
}

TEST(DdsPayloadCheck, AbsurdCountsAreRejectedBeforeAllocating) {
  // Every aligned 4-byte word of every payload set to a huge count in turn:
  // a string or sequence length that large can never fit what remains, so
  // whichever field it lands in, the check either refuses it without
  // allocating or (a plain number) accepts a message no larger than the
  // payload.
  size_t refused = 0;
  for (const auto& e : corpus()) {
    auto check = make_payload_check(e.type);
    const bool be = e.payload[1] == 0;
    for (size_t off = 4; off + 4 <= e.payload.size(); off += 4) {
      for (uint32_t huge : {0x7fffffffu, 0xffffffffu, 0x10000000u}) {
        auto p = e.payload;
        for (int i = 0; i < 4; ++i) p[off + (be ? 3 - i : i)] = static_cast<uint8_t>(huge >> (8 * i));
        if (!accepts(*check, p, p.size())) ++refused;
      }
    }
  }
  EXPECT_GT(refused, 100u);
  // A cloud claiming 2^31 bytes of data in a 200-byte payload names the field.
  io::testing::RandomMessages r(3);
  io::msg::PointCloud2 c = r.cloud(4);
  auto p = io::encode(c);
  // ... row_step, data's u32 count, data, is_dense (one byte, last).
  const size_t data_len_at = p.size() - 1 - c.data.size() - 4;
  uint32_t n = 0;
  std::memcpy(&n, p.data() + data_len_at, 4);
  ASSERT_EQ(n, c.data.size());
  const uint32_t claim = 0x80000000u;
  std::memcpy(p.data() + data_len_at, &claim, 4);
  auto check = make_payload_check("sensor_msgs/msg/PointCloud2");
  const std::string err = error_of([&] { check->check(p.data(), p.size()); });
  EXPECT_NE(err.find("field 'data'"), std::string::npos) << err;
  EXPECT_NE(err.find("sequence of 2147483648 elements"), std::string::npos) << err;
}

TEST(DdsPayloadCheck, BitFlipsAndCrossTypeNeverCrash) {
  const auto entries = corpus();
  std::mt19937 rng(11);
  std::map<std::string, std::unique_ptr<PayloadCheck>> checks;
  for (const char* t : kFuzzTypes) checks[t] = make_payload_check(t);
  size_t accepted = 0, refused = 0;
  for (const auto& e : entries) {
    // Every payload against every type's check.
    for (auto& [type, check] : checks) (accepts(*check, e.payload, e.payload.size()) ? accepted : refused)++;
    // 300 random flips of 1-3 bits each.
    auto& check = checks[e.type];
    for (int round = 0; round < 300; ++round) {
      auto p = e.payload;
      for (int k = 0, n = 1 + static_cast<int>(rng() % 3); k < n; ++k) p[rng() % p.size()] ^= 1u << (rng() % 8);
      const bool ok = accepts(*check, p, p.size());
      (ok ? accepted : refused)++;
    }
  }
  EXPECT_GT(accepted, 0u);
  EXPECT_GT(refused, 0u);
}

TEST(DdsPayloadCheck, ReceivedPaddingIsRemovedExactly) {
  for (const auto& e : corpus()) {
    auto check = make_payload_check(e.type);
    // Each corpus payload is exactly its message (every strict prefix is
    // rejected, CorpusIsAcceptedAndEveryTruncationRejected).
    const std::vector<uint8_t>& exact = e.payload;
    const size_t n = exact.size();
    const size_t padded = (n + 3) / 4 * 4;
    // Unmarked zero padding (Fast DDS, rmw_fastrtps).
    auto p = exact;
    p.resize(padded, 0);
    EXPECT_EQ(check_received(check.get(), p.data(), p.size()), n) << e.name;
    // Marked padding (XTypes option bits, Cyclone DDS): removed and the bits cleared.
    p = exact;
    p.resize(padded, 0);
    p[3] |= static_cast<uint8_t>(padded - n);
    EXPECT_EQ(check_received(check.get(), p.data(), p.size()), n) << e.name;
    EXPECT_EQ(std::vector<uint8_t>(p.begin(), p.begin() + static_cast<std::ptrdiff_t>(n)), exact) << e.name;
  }
  // A message whose last bytes are zeros keeps them: they are its own.
  io::msg::LoaderCommand c;
  c.header.frame_id = "base_lin";  // 9 bytes with the NUL: the doubles end on a multiple of 4
  const auto bytes = io::encode(c);
  ASSERT_EQ(bytes.size() % 4, 0u);
  auto copy = bytes;
  auto check = make_payload_check("sensvla_msgs/msg/LoaderCommand");
  EXPECT_EQ(check_received(check.get(), copy.data(), copy.size()), bytes.size());
  // Without a check only marked padding can be seen.
  auto raw = bytes;
  raw.resize(bytes.size() + 4, 0);
  EXPECT_EQ(check_received(nullptr, raw.data(), raw.size()), raw.size());
  raw[3] = 3;
  EXPECT_EQ(check_received(nullptr, raw.data(), raw.size()), raw.size() - 3);
}

TEST(DdsPayloadCheck, UnknownTypesGetTheHeaderCheckOnly) {
  auto check = make_payload_check("my_msgs/msg/Custom");
  EXPECT_FALSE(check->full());
  std::vector<uint8_t> ok = {0, 1, 0, 0, 42};
  EXPECT_TRUE(accepts(*check, ok, ok.size()));
  std::vector<uint8_t> xcdr2 = {0, 7, 0, 0, 42};
  EXPECT_FALSE(accepts(*check, xcdr2, xcdr2.size()));
  EXPECT_FALSE(accepts(*check, ok, 3));
}

TEST(DdsPayloadCheck, RuntimeTypesRoundTripAndRejectTruncation) {
  testing::RandomRuntimeMessages r(5);
  for (int i = 0; i < 20; ++i) {
    for (bool be : {false, true}) {
      const auto diag = r.diagnostics();
      const auto bytes = io::encode(diag, be);
      EXPECT_EQ(io::encode(io::decode<io::msg::DiagnosticArray>(bytes.data(), bytes.size()), be), bytes);
      const auto path = r.path();
      const auto pbytes = io::encode(path, be);
      EXPECT_EQ(io::encode(io::decode<io::msg::Path>(pbytes.data(), pbytes.size()), be), pbytes);
      auto dcheck = make_payload_check("diagnostic_msgs/msg/DiagnosticArray");
      auto pcheck = make_payload_check("nav_msgs/msg/Path");
      for (size_t k = 0; k < bytes.size(); ++k) EXPECT_FALSE(accepts(*dcheck, bytes, k)) << k;
      for (size_t k = 0; k < pbytes.size(); ++k) EXPECT_FALSE(accepts(*pcheck, pbytes, k)) << k;
    }
  }
  // The JSON view has rosmsg2-serialization's field names.
  io::msg::DiagnosticArray a;
  a.status.push_back({2, "sensvla/runtime", "stopped", "", {{"mode", "stopped"}}});
  const auto j = io::to_json(a);
  EXPECT_EQ(j["status"][0]["level"], 2);
  EXPECT_EQ(j["status"][0]["values"][0]["key"], "mode");
}

TEST(DdsPayloadCheck, RuntimeTypesHaveSchemas) {
  const std::string s = io::ros2msg_schema("diagnostic_msgs/msg/DiagnosticArray");
  EXPECT_EQ(s.rfind("std_msgs/Header header\ndiagnostic_msgs/DiagnosticStatus[] status\n", 0), 0u) << s;
  EXPECT_NE(s.find("MSG: diagnostic_msgs/KeyValue\nstring key\nstring value\n"), std::string::npos);
  EXPECT_NE(s.find("MSG: builtin_interfaces/Time"), std::string::npos);
  const std::string p = io::ros2msg_schema("nav_msgs/msg/Path");
  EXPECT_NE(p.find("MSG: geometry_msgs/PoseStamped\nstd_msgs/Header header\ngeometry_msgs/Pose pose\n"),
            std::string::npos);
}

// ---- header restamp ----------------------------------------------------------

TEST(DdsRestamp, MovesOnlyTheStampInBothByteOrders) {
  io::testing::RandomMessages r(9);
  for (bool be : {false, true}) {
    io::msg::Imu imu = r.imu();
    imu.header.stamp = {100, 999'999'000};
    auto bytes = io::encode(imu, be);
    EXPECT_EQ(header_stamp_ns(bytes.data(), bytes.size()), 100'999'999'000);
    add_to_header_stamp(bytes.data(), bytes.size(), 2'000'001'500);
    io::msg::Imu moved = imu;
    moved.header.stamp = {103, 500};
    EXPECT_EQ(bytes, io::encode(moved, be));
    add_to_header_stamp(bytes.data(), bytes.size(), -3'000'000'500);
    moved.header.stamp = {100, 0};
    EXPECT_EQ(bytes, io::encode(moved, be));
    EXPECT_NE(error_of([&] { add_to_header_stamp(bytes.data(), bytes.size(), -200'000'000'000); }).find("outside"),
              std::string::npos);
  }
  std::vector<uint8_t> short_payload = {0, 1, 0, 0, 1, 2};
  EXPECT_NE(error_of([&] { header_stamp_ns(short_payload.data(), short_payload.size()); }).find("shorter than 12"),
            std::string::npos);
}

TEST(DdsRestamp, WhichTypesStartWithAHeader) {
  for (const auto& t : known_topics()) {
    const bool want = t.type != "tf2_msgs/msg/TFMessage" && t.type != "std_msgs/msg/String";
    EXPECT_EQ(starts_with_header(t.type), want) << t.type;
  }
  EXPECT_TRUE(starts_with_header("std_msgs/msg/Header"));
  EXPECT_FALSE(starts_with_header("my_msgs/msg/Unknown"));
}

}  // namespace
}  // namespace sensvla::dds
