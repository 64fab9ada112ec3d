// Interop with the official Python libraries of the pinned environment
// (label `interop`), the Python twin of test_interop.cpp:
//  (a) files sensvla writes (zstd, lz4, stored, unchunked, without summary;
//      every message type, a third of them big-endian CDR; a metadata record
//      and an attachment) are read by the
//      `mcap` reader (indexed, and its one-pass stream reader) decoding with
//      `mcap-ros2-support` from the embedded schemas, and by `rosbags`
//      (AnyReader: its MCAP storage reader, types registered from the
//      embedded schemas, its CDR deserialiser): every message, time and
//      field equal to ours;
//  (b) files the Python `mcap` writer (+ mcap_ros2, six layouts) and
//      `rosbags`' rosbag2 MCAP writer (stored and zstd chunks, standard
//      types from rosbags' own Humble definitions) write, with every SPEC §2
//      topic, read in sensvla (through the summary, and by a linear scan
//      that ignores it) with every message, time, topic and byte equal,
//      decode to the same fields, and re-encode to the same bytes.
// Skipped when the pinned Python environment is missing.
#include <gtest/gtest.h>

#include <set>

#include <nlohmann/json.hpp>

#include "core/sha256.h"
#include "io/mcap_reader.h"
#include "io/msg_definitions.h"
#include "io_test_util.h"
#include "test_util.h"

namespace sensvla::io {
namespace {

using nlohmann::json;
using sensvla::testing::reference_python;
using sensvla::testing::run_reference;
using sensvla::testing::TempDir;

#define REQUIRE_PYTHON() \
  if (reference_python().empty()) GTEST_SKIP() << "no pinned Python environment (run scripts/setup.sh)"

void expect_same(const json& ours, const json& theirs, const std::string& where) {
  if (ours == theirs) return;
  ADD_FAILURE() << where << ": fields differ: " << json::diff(theirs, ours).dump().substr(0, 600);
}

json run_json(const std::string& args) {
  auto res = run_reference(args);
  EXPECT_EQ(res.exit_code, 0) << res.err;
  return res.exit_code == 0 ? json::parse(res.out) : json();
}

std::string hex_of(const uint8_t* data, size_t size) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (size_t k = 0; k < size; ++k) {
    out += digits[data[k] >> 4];
    out += digits[data[k] & 15];
  }
  return out;
}

// Our encoding of our decoding of a message (same byte order as the input).
template <class T>
bool reencode_as(const std::string& type, const MessageView& m, std::vector<uint8_t>* out) {
  if (full_type_name(type) != ros_type_name<T>()) return false;
  *out = encode(decode<T>(m.data, m.size), m.size > 1 && m.data[1] == 0);
  return true;
}
std::vector<uint8_t> reencode(const std::string& type, const MessageView& m) {
  std::vector<uint8_t> out;
  bool known = reencode_as<msg::String>(type, m, &out) || reencode_as<msg::PointCloud2>(type, m, &out) ||
               reencode_as<msg::CompressedImage>(type, m, &out) || reencode_as<msg::Image>(type, m, &out) ||
               reencode_as<msg::CameraInfo>(type, m, &out) || reencode_as<msg::Imu>(type, m, &out) ||
               reencode_as<msg::JointState>(type, m, &out) || reencode_as<msg::Odometry>(type, m, &out) ||
               reencode_as<msg::TFMessage>(type, m, &out) || reencode_as<msg::LoaderCommand>(type, m, &out);
  EXPECT_TRUE(known) << type;
  return out;
}

// ------------------------------------------------------------ ours -> Python

struct Layout {
  const char* name;
  Compression compression;
  bool chunked, summary;
};
const Layout kOurLayouts[] = {{"zstd", Compression::Zstd, true, true},
                              {"lz4", Compression::Lz4, true, true},
                              {"stored", Compression::None, true, true},
                              {"unchunked", Compression::None, false, true},
                              {"no_summary", Compression::Zstd, true, false}};
void PrintTo(const Layout& l, std::ostream* os) { *os << l.name; }
constexpr int kRounds = 9;  // rounds 2, 5, 8 are big-endian CDR

Attachment attachment() {
  Attachment a;
  a.log_time = 1'000'000'123, a.create_time = 17;
  a.name = "calibration.yaml", a.media_type = "application/yaml";
  for (int i = 0; i < 3000; ++i) a.data += static_cast<char>(i * 7 % 251);
  return a;
}

size_t write_ours(const Layout& l, const std::string& path) {
  WriterOptions o;
  o.compression = l.compression;
  o.chunked = l.chunked;
  o.summary = l.summary;
  o.chunk_size = 4096;
  McapWriter w(path, o);
  size_t written = testing::write_recording(w, kRounds);
  w.write_metadata({"sensvla", {{"scenario", "loading"}, {"seed", "4"}, {"simulator", "0.1.0"}}});
  w.write_attachment(attachment());
  w.close();
  return written;
}

// Calls fn(sample, round, index in the file) for every message write_ours wrote.
template <class F>
void for_each_written(F fn) {
  size_t i = 0;
  for (int round = 0; round < kRounds; ++round) {
    for (const auto& s : testing::one_of_each(1 + round, round % 3 == 2)) fn(s, round, i++);
  }
}

class PyReadsSensvla : public ::testing::TestWithParam<Layout> {};

TEST_P(PyReadsSensvla, McapRos2DecodesEveryMessage) {
  REQUIRE_PYTHON();
  const Layout& l = GetParam();
  TempDir dir;
  const size_t written = write_ours(l, dir.file("ours.mcap"));
  for (bool stream : {false, true}) {
    json got = run_json("mcap_read.py " + dir.file("ours.mcap") + (stream ? " --stream" : ""));
    ASSERT_TRUE(got.is_object());
    const std::string how = std::string(l.name) + (stream ? " stream" : " indexed");
    EXPECT_EQ(got["profile"], "ros2") << how;
    if (l.summary) {
      EXPECT_EQ(got["message_count"], written) << how;
    } else {
      EXPECT_TRUE(got["message_count"].is_null()) << how;
    }
    if (l.chunked && l.summary) {
      EXPECT_GT(got["chunk_count"].get<int>(), 1) << how;
    }
    EXPECT_EQ(got["metadata"]["sensvla"]["scenario"], "loading") << how;
    const Attachment a = attachment();
    ASSERT_EQ(got["attachments"].size(), 1u) << how;
    const json& ga = got["attachments"][0];
    EXPECT_EQ(ga["name"], a.name) << how;
    EXPECT_EQ(ga["media_type"], a.media_type) << how;
    EXPECT_EQ(ga["log_time"], a.log_time) << how;
    EXPECT_EQ(ga["create_time"], a.create_time) << how;
    EXPECT_EQ(ga["sha256"], sha256_hex(a.data.data(), a.data.size())) << how;
    if (l.summary && !stream) {
      EXPECT_EQ(ga["crc_ok"], true) << how;  // checked where the summary indexes the record
    }
    const json& msgs = got["messages"];
    ASSERT_EQ(msgs.size(), written) << how;
    for_each_written([&](const testing::Sample& s, int round, size_t i) {
      const json& m = msgs[i];
      const std::string where = how + ": " + s.type + " round " + std::to_string(round);
      EXPECT_EQ(m["topic"], s.topic) << where;
      EXPECT_EQ(m["schema"], full_type_name(s.type)) << where;
      EXPECT_EQ(m["schema_encoding"], "ros2msg") << where;
      EXPECT_EQ(m["message_encoding"], "cdr") << where;
      EXPECT_EQ(m["sequence"], round) << where;
      EXPECT_EQ(m["publish_time"].get<uint64_t>(), m["log_time"].get<uint64_t>() + 7) << where;
      expect_same(s.json, m["message"], where);
    });
  }
}

TEST_P(PyReadsSensvla, RosbagsDecodesEveryMessage) {
  REQUIRE_PYTHON();
  const Layout& l = GetParam();
  TempDir dir;
  const size_t written = write_ours(l, dir.file("ours.mcap"));
  json got = run_json("rosbags_read.py " + dir.file("ours.mcap"));
  ASSERT_TRUE(got.is_object());
  EXPECT_EQ(got["message_count"], written);
  EXPECT_EQ(got["topics"]["/vehicle/command"]["type"], "sensvla_msgs/msg/LoaderCommand");
  EXPECT_EQ(got["topics"]["/vehicle/command"]["count"], kRounds);
  const json& msgs = got["messages"];
  ASSERT_EQ(msgs.size(), written);
  for_each_written([&](const testing::Sample& s, int round, size_t i) {
    const json& m = msgs[i];
    const std::string where = std::string(l.name) + ": " + s.type + " round " + std::to_string(round);
    EXPECT_EQ(m["topic"], s.topic) << where;
    EXPECT_EQ(m["schema"], full_type_name(s.type)) << where;
    // write_recording's times: a round every 10 ms, its messages 1 us apart.
    EXPECT_EQ(m["log_time"].get<uint64_t>(), 1'000'000'000ull + round * 10'000'000ull + (i % 13) * 1000) << where;
    expect_same(s.json, m["message"], where);
  });
}

INSTANTIATE_TEST_SUITE_P(Layouts, PyReadsSensvla, ::testing::ValuesIn(kOurLayouts),
                         [](const ::testing::TestParamInfo<Layout>& info) { return std::string(info.param.name); });

// ------------------------------------------------------------ Python -> ours

// Every message of `want` (mcap_write.py / rosbags_write.py expected.json
// entries, in write order) read back from `path` in file order.
// With `scan`, the summary is ignored and the reader finds schemas, channels
// and chunks by scanning (rosbags puts its schemas and channels inside the
// first chunk, not at the top level).
void expect_reads(const std::string& path, const json& want, const std::string& what, bool has_summary, bool scan) {
  ASSERT_GT(want.size(), 100u) << what;
  ReaderOptions ro;
  ro.force_linear_scan = scan;
  auto reader = McapReader::open(path, ro);
  EXPECT_TRUE(reader->problems().empty()) << what << ": " << reader->problems()[0].message;
  if (!scan) {
    EXPECT_EQ(reader->has_summary(), has_summary) << what;
  }
  EXPECT_EQ(reader->header().profile, "ros2") << what;
  size_t i = 0;
  ReadOptions file_order;
  file_order.order = ReadOptions::Order::File;
  reader->read_messages(file_order, [&](const MessageView& m) {
    ASSERT_LT(i, want.size()) << what;
    const json& w = want[i++];
    const std::string where = what + " message " + std::to_string(i - 1) + " (" + w["topic"].get<std::string>() + ")";
    EXPECT_EQ(m.channel->topic, w["topic"]) << where;
    EXPECT_EQ(m.channel->message_encoding, "cdr") << where;
    ASSERT_NE(m.schema, nullptr) << where;
    EXPECT_EQ(m.schema->name, w["schema"]) << where;
    EXPECT_EQ(m.schema->encoding, "ros2msg") << where;
    EXPECT_EQ(m.log_time, w["log_time"].get<uint64_t>()) << where;
    EXPECT_EQ(m.publish_time, w["publish_time"].get<uint64_t>()) << where;
    EXPECT_EQ(m.sequence, w["sequence"].get<uint32_t>()) << where;
    const std::string data_hex = hex_of(m.data, m.size);
    EXPECT_EQ(data_hex, w["cdr"]) << where;
    expect_same(decode_to_json(m.schema->name, m.data, m.size), w["message"], where);
    const std::vector<uint8_t> again = reencode(m.schema->name, m);
    EXPECT_EQ(hex_of(again.data(), again.size()), data_hex) << where << ": our encoding differs";
  });
  EXPECT_EQ(i, want.size()) << what;
  // Every SPEC topic is there.
  std::set<std::string> topics;
  for (const auto& [id, c] : reader->channels()) topics.insert(c.topic);
  EXPECT_EQ(topics.size(), 17u) << what;
  // A topic-filtered, time-bounded, log-time-ordered read agrees too.
  ReadOptions q;
  q.topics = {"/vehicle/command", "/sensors/imu_cab"};
  q.start_time = want[50]["log_time"].get<uint64_t>();
  q.end_time = want[150]["log_time"].get<uint64_t>();
  std::vector<uint64_t> expected_times, got_times;
  for (size_t k = 50; k <= 150; ++k) {
    if (want[k]["topic"] == "/vehicle/command" || want[k]["topic"] == "/sensors/imu_cab") {
      expected_times.push_back(want[k]["log_time"].get<uint64_t>());
    }
  }
  reader->read_messages(q, [&](const MessageView& m) { got_times.push_back(m.log_time); });
  EXPECT_EQ(got_times, expected_times) << what;
}

// Schemas of every known type, as sensvla embeds them.
std::string write_defs(const TempDir& dir) {
  json defs = json::object();
  for (const auto& type : known_msg_types()) defs[type] = ros2msg_schema(type);
  sensvla::testing::write_bytes(dir.file("defs.json"), defs.dump());
  return dir.file("defs.json");
}

class SensvlaReadsPyMcap : public ::testing::TestWithParam<const char*> {
 protected:
  static void SetUpTestSuite() {
    if (reference_python().empty()) return;
    dir_ = new TempDir();
    auto res = run_reference("mcap_write.py " + dir_->path() + " " + write_defs(*dir_));
    ASSERT_EQ(res.exit_code, 0) << res.err;
    expected_ = new json(json::parse(sensvla::testing::read_bytes(dir_->file("expected.json"))));
  }
  static void TearDownTestSuite() {
    delete expected_;
    delete dir_;
    expected_ = nullptr;
    dir_ = nullptr;
  }
  static TempDir* dir_;
  static json* expected_;
};
TempDir* SensvlaReadsPyMcap::dir_ = nullptr;
json* SensvlaReadsPyMcap::expected_ = nullptr;

TEST_P(SensvlaReadsPyMcap, EveryMessageTimeTopicAndByteEqual) {
  REQUIRE_PYTHON();
  ASSERT_NE(expected_, nullptr);
  const std::string layout = GetParam();
  const std::string path = dir_->file(layout + ".mcap");
  for (bool scan : {false, true}) {
    expect_reads(path, (*expected_)[layout], layout + (scan ? " scanned" : ""),
                 layout.find("no_summary") == std::string::npos, scan);
  }
  auto reader = McapReader::open(path);
  EXPECT_EQ(reader->indexed(), layout == "zstd" || layout == "lz4" || layout == "stored");
  auto meta = reader->metadata();
  ASSERT_EQ(meta.size(), 1u);
  EXPECT_EQ(meta[0].name, "sensvla");
  EXPECT_EQ(meta[0].metadata.at("scenario"), "driving");
}

INSTANTIATE_TEST_SUITE_P(Layouts, SensvlaReadsPyMcap,
                         ::testing::Values("zstd", "lz4", "stored", "unchunked", "no_summary",
                                           "unchunked_no_summary"));

class SensvlaReadsRosbags : public ::testing::TestWithParam<const char*> {
 protected:
  static void SetUpTestSuite() {
    if (reference_python().empty()) return;
    dir_ = new TempDir();
    auto res = run_reference("rosbags_write.py " + dir_->file("bags") + " " + write_defs(*dir_));
    ASSERT_EQ(res.exit_code, 0) << res.err;
    expected_ = new json(json::parse(sensvla::testing::read_bytes(dir_->file("bags/expected.json"))));
  }
  static void TearDownTestSuite() {
    delete expected_;
    delete dir_;
    expected_ = nullptr;
    dir_ = nullptr;
  }
  static TempDir* dir_;
  static json* expected_;
};
TempDir* SensvlaReadsRosbags::dir_ = nullptr;
json* SensvlaReadsRosbags::expected_ = nullptr;

TEST_P(SensvlaReadsRosbags, EveryMessageTimeTopicAndByteEqual) {
  REQUIRE_PYTHON();
  ASSERT_NE(expected_, nullptr);
  const std::string bag = GetParam();
  const std::string path = dir_->file("bags/" + bag + "/" + bag + ".mcap");
  for (bool scan : {false, true}) expect_reads(path, (*expected_)[bag], "rosbags " + bag + (scan ? " scanned" : ""), true, scan);
  auto reader = McapReader::open(path);
  EXPECT_TRUE(reader->indexed());
  // rosbag2's own metadata record, and the type names rosbags writes.
  auto meta = reader->metadata();
  ASSERT_EQ(meta.size(), 1u);
  EXPECT_EQ(meta[0].name, "rosbag2");
  EXPECT_NE(meta[0].metadata.at("serialized_metadata").find("storage_identifier: mcap"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(Bags, SensvlaReadsRosbags, ::testing::Values("stored", "zstd"));

}  // namespace
}  // namespace sensvla::io
