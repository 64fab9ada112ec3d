// Interop with the official TypeScript libraries (label `interop`), pinned in
// third_party/npm/package-lock.json:
//  (a) files written by sensvla, read by @mcap/core's indexed reader (its
//      stream reader for unchunked files, which the indexed one cannot read) and
//      decoded by @foxglove/rosmsg2-serialization from the embedded schema,
//      must give back every message field by field;
//  (b) files written by @mcap/core in six layouts (zstd, lz4, stored,
//      unchunked, each with or without summary) must read in sensvla with
//      every message, time and topic equal, and decode to the same fields.
// Skipped when node or the npm packages are not installed.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "io/mcap_reader.h"
#include "io/msg_definitions.h"
#include "io_test_util.h"
#include "test_util.h"

namespace sensvla::io {
namespace {

using nlohmann::json;
using sensvla::testing::run;
using sensvla::testing::source_path;
using sensvla::testing::TempDir;

bool have_node() { return sensvla::testing::have_mcap_node(); }

#define REQUIRE_NODE() \
  if (!have_node()) GTEST_SKIP() << "node or third_party/npm/node_modules missing (run scripts/setup.sh)"

std::string node(const std::string& script) { return "node " + source_path("scripts/mcap/" + script); }

// Field-by-field comparison with a readable account of the first differences.
void expect_same(const json& ours, const json& theirs, const std::string& where) {
  if (ours == theirs) return;
  ADD_FAILURE() << where << ": fields differ: " << json::diff(theirs, ours).dump().substr(0, 600);
}

void check_read_by_mcap_core(Compression c, bool chunked) {
  REQUIRE_NODE();
  TempDir dir;
  const std::string path = dir.file("sensvla.mcap");
  WriterOptions o;
  o.compression = c;
  o.chunked = chunked;
  o.chunk_size = 4096;
  size_t written = 0;
  {
    McapWriter w(path, o);
    written = testing::write_recording(w, 9);  // rounds 2, 5, 8 are big-endian CDR
    w.write_metadata({"sensvla", {{"scenario", "loading"}, {"seed", "4"}, {"simulator", "0.1.0"}}});
    w.close();
  }
  // @mcap/core's indexed reader reads only chunked files; unchunked ones go
  // through its stream reader.
  auto res = run(node("read_decode.cjs") + " " + path + (chunked ? "" : " --stream"));
  ASSERT_EQ(res.exit_code, 0) << res.err;
  json got = json::parse(res.out);
  EXPECT_EQ(got["profile"], "ros2");
  EXPECT_EQ(got["message_count"], written);
  EXPECT_EQ(got["metadata"]["sensvla"]["scenario"], "loading");
  if (chunked) {
    EXPECT_GT(got["chunk_count"].get<int>(), 1);
  }
  const json& msgs = got["messages"];
  ASSERT_EQ(msgs.size(), written);
  size_t i = 0;
  for (int round = 0; round < 9; ++round) {
    for (const auto& s : testing::one_of_each(1 + round, round % 3 == 2)) {
      const json& m = msgs[i];
      const std::string where = s.type + " round " + std::to_string(round);
      EXPECT_EQ(m["topic"], s.topic) << where;
      EXPECT_EQ(m["schema"], s.type) << where;
      EXPECT_EQ(m["schema_encoding"], "ros2msg");
      EXPECT_EQ(m["message_encoding"], "cdr");
      EXPECT_EQ(m["sequence"], round) << where;
      EXPECT_EQ(m["publish_time"].get<uint64_t>(), m["log_time"].get<uint64_t>() + 7) << where;
      expect_same(s.json, m["message"], where);
      ++i;
    }
  }
}

TEST(InteropMcapCore, ReadsSensvlaZstdFile) { check_read_by_mcap_core(Compression::Zstd, true); }
TEST(InteropMcapCore, ReadsSensvlaLz4File) { check_read_by_mcap_core(Compression::Lz4, true); }
TEST(InteropMcapCore, ReadsSensvlaStoredFile) { check_read_by_mcap_core(Compression::None, true); }
TEST(InteropMcapCore, ReadsSensvlaUnchunkedFile) { check_read_by_mcap_core(Compression::None, false); }

class InteropSensvlaReads : public ::testing::TestWithParam<const char*> {
 protected:
  static void SetUpTestSuite() {
    if (!have_node()) return;
    dir_ = new TempDir();
    json defs = json::object();
    for (const auto& type : known_msg_types()) defs[type] = ros2msg_schema(type);
    sensvla::testing::write_bytes(dir_->file("defs.json"), defs.dump());
    auto res = run(node("write_reference.cjs") + " " + dir_->path() + " " + dir_->file("defs.json"));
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
TempDir* InteropSensvlaReads::dir_ = nullptr;
json* InteropSensvlaReads::expected_ = nullptr;

TEST_P(InteropSensvlaReads, EveryMessageTimeAndTopicEqual) {
  REQUIRE_NODE();
  ASSERT_NE(expected_, nullptr);
  const std::string layout = GetParam();
  const json& want = (*expected_)[layout];
  ASSERT_GT(want.size(), 100u);
  auto reader = McapReader::open(dir_->file(layout + ".mcap"));
  EXPECT_TRUE(reader->problems().empty()) << reader->problems()[0].message;
  const bool has_summary = layout.find("no_summary") == std::string::npos;
  EXPECT_EQ(reader->has_summary(), has_summary);
  EXPECT_EQ(reader->indexed(), has_summary && layout != "unchunked");
  size_t i = 0;
  reader->read_messages({}, [&](const MessageView& m) {
    ASSERT_LT(i, want.size());
    const json& w = want[i++];
    const std::string where = layout + " message " + std::to_string(i - 1);
    EXPECT_EQ(m.channel->topic, w["topic"]) << where;
    ASSERT_NE(m.schema, nullptr);
    EXPECT_EQ(m.schema->name, w["schema"]) << where;
    EXPECT_EQ(m.log_time, w["log_time"].get<uint64_t>()) << where;
    EXPECT_EQ(m.publish_time, w["publish_time"].get<uint64_t>()) << where;
    EXPECT_EQ(m.sequence, w["sequence"].get<uint32_t>()) << where;
    static const char* hex = "0123456789abcdef";
    std::string data_hex;
    for (size_t k = 0; k < m.size; ++k) {
      data_hex += hex[m.data[k] >> 4];
      data_hex += hex[m.data[k] & 15];
    }
    EXPECT_EQ(data_hex, w["cdr"]) << where;
    expect_same(decode_to_json(m.schema->name, m.data, m.size), w["message"], where);
  });
  EXPECT_EQ(i, want.size());
  auto meta = reader->metadata();
  ASSERT_EQ(meta.size(), 1u);
  EXPECT_EQ(meta[0].metadata.at("scenario"), "driving");
  // A topic-filtered, time-bounded read agrees with the reference too.
  ReadOptions q;
  q.topics = {"/vehicle/command"};
  q.start_time = want[50]["log_time"].get<uint64_t>();
  q.end_time = want[150]["log_time"].get<uint64_t>();
  size_t expected_count = 0;
  for (size_t k = 50; k <= 150; ++k) expected_count += want[k]["topic"] == "/vehicle/command";
  EXPECT_EQ(reader->read_messages(q, [](const MessageView&) {}), expected_count);
}

INSTANTIATE_TEST_SUITE_P(Layouts, InteropSensvlaReads,
                         ::testing::Values("zstd", "lz4", "stored", "unchunked", "no_summary",
                                           "unchunked_no_summary"));

}  // namespace
}  // namespace sensvla::io
