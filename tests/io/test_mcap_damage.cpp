// The reader on damaged input: every prefix of small files (a recording cut
// short at any byte), flipped bits in chunks and in the summary, wrong
// magic, and record lengths that run past the end of the file. Damage must
// never crash; what is still readable must be read, and the problem must be
// reported with its offset.
#include <gtest/gtest.h>

#include <cstring>
#include <set>

#include "core/error.h"
#include "io/mcap_reader.h"
#include "io/mcap_writer.h"
#include "io_test_util.h"

namespace sensvla::io {
namespace {

struct Msg {
  uint64_t log_time, end_offset;
  std::string topic;
  std::vector<uint8_t> data;
  bool operator<(const Msg& o) const { return std::tie(log_time, topic, data) < std::tie(o.log_time, o.topic, o.data); }
};

std::vector<Msg> read_all(McapReader& r) {
  std::vector<Msg> out;
  r.read_messages({}, [&](const MessageView& m) {
    out.push_back({m.log_time, m.end_offset, m.channel->topic, std::vector<uint8_t>(m.data, m.data + m.size)});
  });
  return out;
}

std::string recording(WriterOptions o, int rounds) {
  std::string bytes;
  McapWriter w(std::make_unique<StringSink>(&bytes), o);
  testing::write_recording(w, rounds);
  w.write_metadata({"sensvla", {{"scenario", "driving"}}});
  w.close();
  return bytes;
}

// Reads a prefix; returns false when the reader refused the file outright.
bool read_prefix(const std::string& bytes, size_t n, std::vector<Msg>* msgs, size_t* problems) {
  try {
    McapReader r(view_source(reinterpret_cast<const uint8_t*>(bytes.data()), n));
    *msgs = read_all(r);
    r.metadata();
    *problems = r.problems().size();
    return true;
  } catch (const Error& e) {
    return false;
  }
}

void check_every_prefix(const WriterOptions& o, int rounds) {
  const std::string bytes = recording(o, rounds);
  McapReader full(memory_source(bytes));
  const std::vector<Msg> all = read_all(full);
  ASSERT_FALSE(all.empty());
  std::set<Msg> all_set(all.begin(), all.end());
  size_t refused = 0;
  for (size_t n = 0; n < bytes.size(); ++n) {
    std::vector<Msg> got;
    size_t problems = 0;
    if (!read_prefix(bytes, n, &got, &problems)) {
      ++refused;
      continue;
    }
    EXPECT_GT(problems, 0u) << "cut at " << n << " of " << bytes.size() << " went unnoticed";
    std::set<Msg> got_set(got.begin(), got.end());
    for (const Msg& m : got) EXPECT_TRUE(all_set.count(m)) << "invented message at cut " << n;
    for (const Msg& m : all) {
      if (m.end_offset <= n) {
        ASSERT_TRUE(got_set.count(m)) << "lost message ending at " << m.end_offset << " with cut at " << n;
      }
    }
  }
  // Only prefixes without a whole Header record are refused.
  EXPECT_LE(refused, 8u + 9 + 4 + 4 + 64);
  EXPECT_GE(refused, 8u + 9);
}

TEST(McapDamage, EveryPrefixOfAnUnchunkedFile) {
  WriterOptions o;
  o.chunked = false;
  check_every_prefix(o, 3);
}

TEST(McapDamage, EveryPrefixOfAStoredChunkFile) {
  WriterOptions o;
  o.compression = Compression::None;
  o.chunk_size = 1500;
  check_every_prefix(o, 3);
}

TEST(McapDamage, EveryPrefixOfAZstdChunkFile) {
  WriterOptions o;
  o.chunk_size = 1500;
  check_every_prefix(o, 3);
}

TEST(McapDamage, EveryPrefixOfAnLz4FileWithoutSummary) {
  WriterOptions o;
  o.compression = Compression::Lz4;
  o.summary = false;
  o.chunk_size = 1500;
  check_every_prefix(o, 3);
}

void check_bit_flips(Compression c) {
  WriterOptions o;
  o.compression = c;
  o.chunk_size = 2048;
  const std::string clean = recording(o, 40);
  McapReader ref(memory_source(clean));
  const auto all = read_all(ref);
  const auto chunks = ref.chunk_indexes();
  ASSERT_GT(chunks.size(), 5u);
  for (size_t k = 0; k < chunks.size(); k += 3) {
    const ChunkIndex& ci = chunks[k];
    std::string bytes = clean;
    // The middle of the chunk's records (past its fixed header fields).
    const size_t at = ci.chunk_start_offset + ci.chunk_length - ci.compressed_size / 2 - 1;
    bytes[at] = static_cast<char>(bytes[at] ^ 0x10);
    std::vector<Problem> seen;
    ReaderOptions ro;
    ro.on_problem = [&](const Problem& p) { seen.push_back(p); };
    McapReader r(memory_source(bytes), ro);
    auto got = read_all(r);
    ASSERT_EQ(seen.size(), 1u) << "chunk " << k;
    EXPECT_EQ(seen[0].offset, ci.chunk_start_offset);
    EXPECT_NE(seen[0].message.find("Chunk"), std::string::npos) << seen[0].message;
    const uint64_t chunk_end = ci.chunk_start_offset + ci.chunk_length;
    size_t expected = 0;
    std::set<Msg> got_set(got.begin(), got.end());
    for (const Msg& m : all) {
      const bool in_chunk = c == Compression::None
                                ? (m.end_offset > ci.chunk_start_offset && m.end_offset <= chunk_end)
                                : m.end_offset == chunk_end;
      if (in_chunk) continue;
      ++expected;
      EXPECT_TRUE(got_set.count(m)) << "message outside the damaged chunk lost";
    }
    EXPECT_EQ(got.size(), expected);
  }
}

TEST(McapDamage, BitFlipInZstdChunkSkipsOnlyThatChunk) { check_bit_flips(Compression::Zstd); }
TEST(McapDamage, BitFlipInLz4ChunkSkipsOnlyThatChunk) { check_bit_flips(Compression::Lz4); }
TEST(McapDamage, BitFlipInStoredChunkIsACrcError) { check_bit_flips(Compression::None); }

TEST(McapDamage, DamagedSummaryFallsBackToScanning) {
  std::string bytes = recording({}, 10);
  McapReader clean(memory_source(bytes));
  const size_t n = read_all(clean).size();
  const size_t footer = bytes.size() - 8 - kFooterRecord;
  Footer f = parse_footer(reinterpret_cast<const uint8_t*>(bytes.data()) + footer + 9, 20, footer + 9);
  bytes[f.summary_start + 20] ^= 0x01;
  McapReader r(memory_source(bytes));
  EXPECT_FALSE(r.indexed());
  ASSERT_FALSE(r.problems().empty());
  EXPECT_NE(r.problems()[0].message.find("summary CRC mismatch"), std::string::npos) << r.problems()[0].message;
  EXPECT_EQ(read_all(r).size(), n);
  EXPECT_EQ(r.metadata().size(), 1u);
}

TEST(McapDamage, ChunkIndexPastEndOfFileIsCaughtWithoutCrcs) {
  WriterOptions o;
  o.crcs = false;
  o.chunk_size = 2048;
  std::string bytes = recording(o, 10);
  McapReader clean(memory_source(bytes));
  const size_t n = read_all(clean).size();
  const size_t footer = bytes.size() - 8 - kFooterRecord;
  const auto* d = reinterpret_cast<const uint8_t*>(bytes.data());
  Footer f = parse_footer(d + footer + 9, 20, footer + 9);
  // Find the first ChunkIndex in the summary and make its chunk_length huge.
  for (uint64_t at = f.summary_start; at < footer;) {
    uint64_t len;
    std::memcpy(&len, d + at + 1, 8);
    if (d[at] == static_cast<uint8_t>(Op::ChunkIndex)) {
      uint64_t huge = uint64_t(1) << 60;
      std::memcpy(&bytes[at + 9 + 24], &huge, 8);
      break;
    }
    at += 9 + len;
  }
  McapReader r(memory_source(bytes));
  EXPECT_FALSE(r.indexed());
  ASSERT_FALSE(r.problems().empty());
  EXPECT_NE(r.problems()[0].message.find("outside the data section"), std::string::npos) << r.problems()[0].message;
  EXPECT_EQ(read_all(r).size(), n);
}

TEST(McapDamage, RecordLengthPastEndOfFileStopsTheScanThere) {
  WriterOptions o;
  o.chunked = false;
  std::string bytes = recording(o, 5);
  McapReader clean(memory_source(bytes));
  const auto all = read_all(clean);
  // Corrupt the length of the 20th message record.
  const Msg& victim = all[19];
  const uint64_t record_at = victim.end_offset - victim.data.size() - kMessageHeaderSize - kRecordPrefix;
  ASSERT_EQ(bytes[record_at], static_cast<char>(Op::Message));
  uint64_t huge = 0xFFFFFFFFFFull;
  std::memcpy(&bytes[record_at + 1], &huge, 8);
  McapReader r(memory_source(bytes));
  auto got = read_all(r);
  ASSERT_EQ(got.size(), 19u);
  for (size_t i = 0; i < 19; ++i) EXPECT_EQ(got[i].data, all[i].data);
  ASSERT_FALSE(r.problems().empty());
  bool named = false;
  for (const auto& p : r.problems()) named = named || (p.offset == record_at && p.message.find("claims") != std::string::npos);
  EXPECT_TRUE(named) << r.problems()[0].message;
}

TEST(McapDamage, WrongMagicAndTinyFilesAreRefused) {
  std::string bytes = recording({}, 1);
  std::string wrong = bytes;
  wrong[1] = 'X';
  try {
    McapReader r(memory_source(wrong, "bad.mcap"));
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.exit_code(), 2);
    EXPECT_NE(std::string(e.what()).find("bad.mcap: not an MCAP file"), std::string::npos) << e.what();
  }
  EXPECT_THROW(McapReader(memory_source("")), Error);
  EXPECT_THROW(McapReader(memory_source(bytes.substr(0, 12))), Error);
  std::string not_header = bytes;
  not_header[8] = 0x05;
  EXPECT_THROW(McapReader(memory_source(not_header)), Error);
}

TEST(McapDamage, UnknownChannelIsReportedOnce) {
  std::string bytes;
  WriterOptions o;
  o.chunked = false;
  o.summary = false;  // the summary's copy of the channel would repair the damage
  McapWriter w(std::make_unique<StringSink>(&bytes), o);
  uint16_t ch = add_ros2_channel(w, "/task/prompt", "std_msgs/msg/String");
  auto m = encode(msg::String{"x"});
  for (int i = 0; i < 3; ++i) w.write_message(ch, i, i, m.data(), m.size());
  w.close();
  // Re-point the channel record's id so messages refer to a missing channel.
  size_t at = bytes.find("/task/prompt");
  ASSERT_NE(at, std::string::npos);
  bytes[at - 4 - 4] = 9;  // Channel: id u16, schema_id u16, topic length u32, topic
  McapReader r(memory_source(bytes), {true, true, nullptr, nullptr});
  EXPECT_EQ(read_all(r).size(), 0u);
  size_t unknown = 0;
  for (const auto& p : r.problems()) unknown += p.message.find("unknown channel id 0") != std::string::npos;
  EXPECT_EQ(unknown, 1u);
}

}  // namespace
}  // namespace sensvla::io
