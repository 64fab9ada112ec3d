// CDR encoding checked byte for byte against hand-computed XCDR1 layouts
// (independent of Fast-CDR), big-endian payloads, random round trips of
// every message type, and the decoders' behaviour on malformed input.
#include <gtest/gtest.h>

#include <cstring>

#include "core/error.h"
#include "io/cdr.h"
#include "io/msg_definitions.h"
#include "io_test_util.h"

namespace sensvla::io {
namespace {

using testing::RandomMessages;

std::vector<uint8_t> le32(uint32_t v) { return {uint8_t(v), uint8_t(v >> 8), uint8_t(v >> 16), uint8_t(v >> 24)}; }
std::vector<uint8_t> le64d(double d) {
  uint8_t b[8];
  std::memcpy(b, &d, 8);
  return std::vector<uint8_t>(b, b + 8);
}
void append(std::vector<uint8_t>& a, const std::vector<uint8_t>& b) { a.insert(a.end(), b.begin(), b.end()); }

TEST(Cdr, StringLayoutHasLengthWithNulAndLittleEndianHeader) {
  auto bytes = encode(msg::String{"ab"});
  std::vector<uint8_t> want = {0, 1, 0, 0, 3, 0, 0, 0, 'a', 'b', 0};
  EXPECT_EQ(bytes, want);
  EXPECT_EQ(decode<msg::String>(bytes.data(), bytes.size()).data, "ab");
  // The empty string is still a length of 1 and a NUL.
  auto empty = encode(msg::String{""});
  EXPECT_EQ(empty, (std::vector<uint8_t>{0, 1, 0, 0, 1, 0, 0, 0, 0}));
}

TEST(Cdr, Float64AfterOddSizedStringIsPaddedToEight) {
  msg::LoaderCommand c;
  c.header.stamp = {5, 6};
  c.header.frame_id = "ab";  // payload 12..14, pad byte 15, vx at payload 16
  c.vx = 1.5;
  c.articulation = -0.25;
  c.boom_rate = 2;
  c.bucket_rate = -3;
  std::vector<uint8_t> want = {0, 1, 0, 0};
  append(want, le32(5));
  append(want, le32(6));
  append(want, le32(3));
  append(want, {'a', 'b', 0, 0});
  for (double d : {1.5, -0.25, 2.0, -3.0}) append(want, le64d(d));
  EXPECT_EQ(encode(c), want);
  auto back = decode<msg::LoaderCommand>(want.data(), want.size());
  EXPECT_EQ(back.header.frame_id, "ab");
  EXPECT_EQ(back.vx, 1.5);
  EXPECT_EQ(back.bucket_rate, -3.0);
}

TEST(Cdr, Float64AlignmentCountsFromPayloadNotBuffer) {
  // frame_id "abcdefg": payload 12 + 8 = 20, so vx is padded to 24, i.e.
  // buffer offset 28: aligned relative to the payload, not to byte 0.
  msg::LoaderCommand c;
  c.header.frame_id = "abcdefg";
  c.vx = 42;
  auto bytes = encode(c);
  ASSERT_EQ(bytes.size(), 4u + 24 + 32);
  double vx;
  std::memcpy(&vx, bytes.data() + 28, 8);
  EXPECT_EQ(vx, 42.0);
}

TEST(Cdr, SequenceOfStructsAlignsEachElement) {
  msg::TFMessage tf;
  for (const char* frame : {"a", "abcd"}) {
    msg::TransformStamped t;
    t.header.frame_id = frame;
    t.child_frame_id = "xyz";
    t.transform.translation = {1, 2, 3};
    tf.transforms.push_back(t);
  }
  auto bytes = encode(tf);
  // Element 0: count(4) sec(4) nsec(4) len(4) "a\0"(2) pad(2) len(4) "xyz\0"(4) -> payload 28,
  // pad to 32, 7 doubles -> 88. Element 1: sec 88, nsec 92, len 96, "abcd\0" 100..104,
  // pad to 108, len 108, "xyz\0" 112..115, doubles at 116 -> padded to 120.
  std::vector<uint8_t> b(bytes.begin() + 4, bytes.end());
  double x0, x1;
  std::memcpy(&x0, b.data() + 32, 8);
  std::memcpy(&x1, b.data() + 120, 8);
  EXPECT_EQ(x0, 1.0);
  EXPECT_EQ(x1, 1.0);
  EXPECT_EQ(b.size(), 120u + 56);
  auto back = decode<msg::TFMessage>(bytes.data(), bytes.size());
  ASSERT_EQ(back.transforms.size(), 2u);
  EXPECT_EQ(back.transforms[1].header.frame_id, "abcd");
  EXPECT_EQ(back.transforms[1].transform.translation.y, 2.0);
}

TEST(Cdr, PointCloudPadsAfterBoolAndKeepsBytes) {
  msg::PointCloud2 c = make_point_cloud({{"x"}}, 2);
  c.header.frame_id = "";  // payload: 4 + 4 + 4 + 1 -> 13, pad to 16
  c.data = {1, 2, 3, 4, 5, 6, 7, 8};
  auto bytes = encode(c);
  std::vector<uint8_t> b(bytes.begin() + 4, bytes.end());
  // height at 16, width at 20, fields count at 24; field "x": len 28, "x\0" 32..33,
  // pad to 36, offset 36, datatype 40, pad to 44, count 44; is_bigendian 48,
  // pad to 52, point_step 52, row_step 56, data count 60, data 64..71, is_dense 72.
  EXPECT_EQ(b[48], 0);
  uint32_t point_step;
  std::memcpy(&point_step, b.data() + 52, 4);
  EXPECT_EQ(point_step, 4u);
  EXPECT_EQ(b[64], 1);
  EXPECT_EQ(b[71], 8);
  EXPECT_EQ(b[72], 1);
  EXPECT_EQ(b.size(), 73u);
}

TEST(Cdr, BigEndianPayloadSwapsEveryPrimitive) {
  msg::LoaderCommand c;
  c.header.stamp = {0x01020304, 0x0A0B0C0D};
  c.header.frame_id = "f";
  c.vx = 1.0;
  auto bytes = encode(c, /*big_endian=*/true);
  EXPECT_EQ(bytes[0], 0);
  EXPECT_EQ(bytes[1], 0);  // CDR_BE
  EXPECT_EQ((std::vector<uint8_t>(bytes.begin() + 4, bytes.begin() + 12)),
            (std::vector<uint8_t>{1, 2, 3, 4, 0x0A, 0x0B, 0x0C, 0x0D}));
  // 1.0 is 3F F0 00.. in big endian, at payload 16 (12 + "f\0" -> 14, pad 16).
  EXPECT_EQ(bytes[20], 0x3F);
  EXPECT_EQ(bytes[21], 0xF0);
  auto back = decode<msg::LoaderCommand>(bytes.data(), bytes.size());
  EXPECT_EQ(back.header.stamp.sec, 0x01020304);
  EXPECT_EQ(back.header.stamp.nanosec, 0x0A0B0C0Du);
  EXPECT_EQ(back.vx, 1.0);
}

TEST(Cdr, RandomRoundTripsOfEveryTypeInBothByteOrders) {
  for (uint32_t seed = 0; seed < 200; ++seed) {
    for (bool be : {false, true}) {
      for (const auto& s : testing::one_of_each(seed, be)) {
        SCOPED_TRACE(s.type + (be ? " BE" : " LE") + " seed " + std::to_string(seed));
        EXPECT_EQ(s.cdr[1], be ? 0 : 1);
        EXPECT_EQ(decode_to_json(s.type, s.cdr.data(), s.cdr.size()), s.json);
      }
    }
  }
}

// The encoder sizes its buffer from a guess per type and starts over with
// twice the room when the message does not fit: long joint names overrun
// the joint-state guess several times; the bytes must be those of a
// buffer that was large enough from the start (the odometry guess fits).
TEST(Cdr, EncodingThatOutgrowsItsGuessIsRetriedWhole) {
  msg::JointState js;
  for (int k = 0; k < 3; ++k) {
    js.name.push_back(std::string(700 + k, static_cast<char>('a' + k)));
    js.position.push_back(0.5 * k), js.velocity.push_back(-k), js.effort.push_back(2.0 * k);
  }
  const std::vector<uint8_t> bytes = encode(js);
  CdrWriter w(false, 1 << 16);
  w.write(js.header.stamp.sec), w.write(js.header.stamp.nanosec), w.write(js.header.frame_id);
  w.write(js.name), w.write(js.position), w.write(js.velocity), w.write(js.effort);
  EXPECT_EQ(bytes, w.take());
  EXPECT_EQ(decode<msg::JointState>(bytes.data(), bytes.size()).name, js.name);
  msg::Odometry odom;
  odom.header.frame_id = "odom", odom.child_frame_id = "base_link";
  for (int k = 0; k < 36; ++k) odom.pose.covariance[k] = k, odom.twist.covariance[k] = -k;
  const std::vector<uint8_t> ob = encode(odom);
  const msg::Odometry back = decode<msg::Odometry>(ob.data(), ob.size());
  EXPECT_EQ(back.child_frame_id, "base_link");
  EXPECT_EQ(back.twist.covariance[35], -35);
}

TEST(Cdr, EveryTruncationFailsWithTypeFieldAndOffset) {
  for (const auto& s : testing::one_of_each(7)) {
    for (size_t n = 0; n < s.cdr.size(); ++n) {
      try {
        decode_to_json(s.type, s.cdr.data(), n);
        ADD_FAILURE() << s.type << " decoded from a " << n << "-byte prefix of " << s.cdr.size();
      } catch (const Error& e) {
        std::string what = e.what();
        EXPECT_EQ(e.exit_code(), 2);
        EXPECT_NE(what.find(s.type), std::string::npos) << what;
        EXPECT_NE(what.find("field '"), std::string::npos) << what;
        EXPECT_NE(what.find("offset"), std::string::npos) << what;
      }
    }
  }
}

TEST(Cdr, HugeSequenceCountIsRejectedBeforeAllocating) {
  RandomMessages r(3);
  auto bytes = encode(r.cloud(4));
  // data's count sits 4 bytes before the data; claim 2^31 points' worth.
  msg::PointCloud2 c = decode<msg::PointCloud2>(bytes.data(), bytes.size());
  size_t data_at = bytes.size() - 1 - c.data.size() - 4;
  uint32_t huge = 0x80000000u;
  std::memcpy(bytes.data() + data_at, &huge, 4);
  try {
    decode<msg::PointCloud2>(bytes.data(), bytes.size());
    FAIL() << "accepted a sequence longer than the message";
  } catch (const Error& e) {
    std::string what = e.what();
    EXPECT_NE(what.find("field 'data'"), std::string::npos) << what;
    EXPECT_NE(what.find("2147483648"), std::string::npos) << what;
  }
}

TEST(Cdr, BadEncapsulationAndBadBoolAreErrors) {
  auto bytes = encode(msg::String{"x"});
  bytes[1] = 0x03;  // PL_CDR_LE: not a ROS 2 message
  EXPECT_THROW(decode<msg::String>(bytes.data(), bytes.size()), Error);
  auto cloud = encode(make_point_cloud({{"x"}}, 0));
  cloud.back() = 7;  // is_dense must be 0 or 1
  EXPECT_THROW(decode<msg::PointCloud2>(cloud.data(), cloud.size()), Error);
}

TEST(MsgDefinitions, SchemaTextConcatenatesDependenciesOnce) {
  std::string text = ros2msg_schema("nav_msgs/msg/Odometry");
  EXPECT_EQ(text.rfind("std_msgs/Header header\n", 0), 0u);
  const std::string sep = std::string(80, '=') + "\nMSG: ";
  for (const char* dep : {"std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/PoseWithCovariance",
                          "geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion",
                          "geometry_msgs/TwistWithCovariance", "geometry_msgs/Twist", "geometry_msgs/Vector3"}) {
    size_t at = text.find(sep + dep + "\n");
    EXPECT_NE(at, std::string::npos) << dep;
    EXPECT_EQ(text.find(sep + dep + "\n", at + 1), std::string::npos) << dep << " listed twice";
  }
  EXPECT_NE(ros2msg_schema("sensvla_msgs/msg/LoaderCommand").find("float64 bucket_rate"), std::string::npos);
  EXPECT_THROW(ros2msg_schema("sensor_msgs/msg/Unknown"), Error);
  EXPECT_EQ(short_type_name("sensor_msgs/msg/Imu"), "sensor_msgs/Imu");
  EXPECT_EQ(full_type_name("sensor_msgs/Imu"), "sensor_msgs/msg/Imu");
}

}  // namespace
}  // namespace sensvla::io
