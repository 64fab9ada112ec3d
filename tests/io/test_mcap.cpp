// MCAP writer and reader round trips: every compression, chunked and not,
// with and without summary; indexed time-range and topic reads; metadata,
// attachments, statistics and the summary layout; the shared chunk cache
// (same messages as an uncached read, its byte bound, damage not cached).
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <set>

#include "core/error.h"
#include "io/chunk_cache.h"
#include "io/crc32.h"
#include "io/msg_definitions.h"
#include "io/mcap_reader.h"
#include "io/mcap_writer.h"
#include "io_test_util.h"
#include "test_util.h"

namespace sensvla::io {
namespace {

struct Read {
  std::string topic, schema;
  uint64_t log_time, publish_time;
  uint32_t sequence;
  std::vector<uint8_t> data;
};

std::vector<Read> read_all(McapReader& r, const ReadOptions& o = {}) {
  std::vector<Read> out;
  r.read_messages(o, [&](const MessageView& m) {
    out.push_back({m.channel->topic, m.schema ? m.schema->name : "", m.log_time, m.publish_time, m.sequence,
                   std::vector<uint8_t>(m.data, m.data + m.size)});
  });
  return out;
}

std::string write_file(const WriterOptions& o, int rounds, size_t* count = nullptr) {
  std::string bytes;
  McapWriter w(std::make_unique<StringSink>(&bytes), o);
  size_t n = testing::write_recording(w, rounds);
  w.write_metadata({"sensvla", {{"scenario", "loading"}, {"seed", "17"}, {"simulator", "0.1.0"}}});
  w.write_attachment({5, 6, "calibration.yaml", "application/yaml", "k: [1, 2, 3]\n", 0});
  w.close();
  if (count) *count = n;
  return bytes;
}

TEST(Crc32, MatchesTheStandardCheckValue) {
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(crc32_update(crc32("1234", 4), "56789", 5), 0xCBF43926u);
  std::string big(1000, 'x');
  EXPECT_EQ(crc32_update(crc32(big.data(), 333), big.data() + 333, 667), crc32(big.data(), big.size()));
  // zlib's fast path against the plain slicing-by-8 reference, every length
  // and alignment up to 300 bytes of random data.
  std::mt19937 rng(1);
  std::string bytes(300, '\0');
  for (auto& c : bytes) c = static_cast<char>(rng());
  for (size_t start = 0; start < 16; ++start) {
    for (size_t n = 0; start + n <= bytes.size(); ++n) {
      ASSERT_EQ(crc32_update(7, bytes.data() + start, n), crc32_reference(7, bytes.data() + start, n)) << start << " " << n;
    }
  }
  EXPECT_EQ(crc32_reference(0, "123456789", 9), 0xCBF43926u);
  // Combining: crc(a + b) from crc(a), crc(b), |b|, including empty parts.
  for (size_t cut : {size_t(0), size_t(1), size_t(150), size_t(299), size_t(300)}) {
    uint32_t a = crc32_reference(0, bytes.data(), cut);
    uint32_t b = crc32_reference(0, bytes.data() + cut, bytes.size() - cut);
    EXPECT_EQ(crc32_combine(a, b, bytes.size() - cut), crc32_reference(0, bytes.data(), bytes.size())) << cut;
  }
}

struct Variant {
  const char* name;
  bool chunked;
  Compression compression;
  bool summary;
  uint64_t chunk_size;
};

class McapRoundTrip : public ::testing::TestWithParam<Variant> {};

TEST_P(McapRoundTrip, EveryMessageComesBackInOrder) {
  const Variant& v = GetParam();
  WriterOptions o;
  o.chunked = v.chunked;
  o.compression = v.compression;
  o.summary = v.summary;
  o.chunk_size = v.chunk_size;
  size_t written = 0;
  std::string bytes = write_file(o, 30, &written);
  McapReader r(memory_source(bytes));
  EXPECT_TRUE(r.problems().empty()) << r.problems()[0].message;
  EXPECT_EQ(r.header().profile, "ros2");
  EXPECT_EQ(r.indexed(), v.summary && v.chunked);
  auto msgs = read_all(r);
  ASSERT_EQ(msgs.size(), written);
  for (size_t i = 1; i < msgs.size(); ++i) EXPECT_LT(msgs[i - 1].log_time, msgs[i].log_time);
  // Content: compare against a fresh generation of the same samples.
  size_t i = 0;
  for (int round = 0; round < 30; ++round) {
    auto samples = testing::one_of_each(1 + round, round % 3 == 2);
    for (const auto& s : samples) {
      ASSERT_EQ(msgs[i].topic, s.topic);
      EXPECT_EQ(msgs[i].schema, s.type);
      EXPECT_EQ(msgs[i].data, s.cdr) << s.topic << " round " << round << " sizes " << msgs[i].data.size() << " "
                                     << s.cdr.size();
      EXPECT_EQ(msgs[i].sequence, static_cast<uint32_t>(round));
      EXPECT_EQ(msgs[i].publish_time, msgs[i].log_time + 7);
      ++i;
    }
  }
  auto meta = r.metadata();
  ASSERT_EQ(meta.size(), 1u);
  EXPECT_EQ(meta[0].name, "sensvla");
  EXPECT_EQ(meta[0].metadata.at("scenario"), "loading");
  auto att = r.attachments();
  ASSERT_EQ(att.size(), 1u);
  EXPECT_EQ(att[0].data, "k: [1, 2, 3]\n");
  EXPECT_NE(att[0].crc, 0u);
  // A linear scan of the same file must agree with the indexed read.
  McapReader scan(memory_source(bytes), {true, true, nullptr, nullptr});
  EXPECT_FALSE(scan.indexed());
  auto scanned = read_all(scan);
  ASSERT_EQ(scanned.size(), msgs.size());
  for (size_t k = 0; k < msgs.size(); ++k) EXPECT_EQ(scanned[k].data, msgs[k].data);
  EXPECT_TRUE(scan.problems().empty()) << scan.problems()[0].message;
}

INSTANTIATE_TEST_SUITE_P(Layouts, McapRoundTrip,
                         ::testing::Values(Variant{"zstd", true, Compression::Zstd, true, 4096},
                                           Variant{"lz4", true, Compression::Lz4, true, 4096},
                                           Variant{"stored", true, Compression::None, true, 4096},
                                           Variant{"one_chunk", true, Compression::Zstd, true, 1 << 30},
                                           Variant{"unchunked", false, Compression::None, true, 0},
                                           Variant{"no_summary", true, Compression::Zstd, false, 4096},
                                           Variant{"unchunked_no_summary", false, Compression::None, false, 0}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(McapReader, TimeRangeAndTopicFilterUseTheIndex) {
  WriterOptions o;
  o.chunk_size = 2048;
  std::string bytes = write_file(o, 50);
  McapReader r(memory_source(bytes));
  ASSERT_TRUE(r.indexed());
  ASSERT_GT(r.chunk_indexes().size(), 10u);
  ReadOptions q;
  q.start_time = 1'000'000'000ull + 10 * 10'000'000ull;  // round 10
  q.end_time = 1'000'000'000ull + 20 * 10'000'000ull - 1;
  q.topics = {"/vehicle/command", "/sensors/imu_front"};
  auto msgs = read_all(r, q);
  ASSERT_EQ(msgs.size(), 20u);
  for (const auto& m : msgs) {
    EXPECT_TRUE(m.topic == "/vehicle/command" || m.topic == "/sensors/imu_front") << m.topic;
    EXPECT_GE(m.log_time, q.start_time);
    EXPECT_LE(m.log_time, q.end_time);
  }
  // The same query by linear scan gives the same answer.
  McapReader scan(memory_source(bytes), {true, true, nullptr, nullptr});
  auto scanned = read_all(scan, q);
  ASSERT_EQ(scanned.size(), msgs.size());
  for (size_t i = 0; i < msgs.size(); ++i) EXPECT_EQ(scanned[i].log_time, msgs[i].log_time);
  q.topics = {"/no/such/topic"};
  EXPECT_EQ(read_all(r, q).size(), 0u);
}

// Groups of >= 1 MiB decompress on prefetch threads; every depth (and no
// prefetch) must give the same messages in the same order, for both
// compressions, with a callback that keeps views from several groups alive
// only as copies.
TEST(McapReader, PrefetchDepthDoesNotChangeWhatIsRead) {
  for (Compression c : {Compression::Zstd, Compression::Lz4, Compression::None}) {
    std::string bytes;
    WriterOptions o;
    o.compression = c;
    o.chunk_size = 1 << 20;
    McapWriter w(std::make_unique<StringSink>(&bytes), o);
    uint16_t ch = add_ros2_channel(w, "/task/prompt", "std_msgs/msg/String");
    std::mt19937 rng(3);
    for (uint64_t t = 0; t < 48; ++t) {
      std::string payload(200'000, 'a');
      for (size_t i = 0; i < payload.size(); i += 97) payload[i] = static_cast<char>('a' + rng() % 26);
      auto m = encode(msg::String{payload + std::to_string(t)});
      w.write_message(ch, t, t, m.data(), m.size());
    }
    w.close();
    McapReader r(memory_source(bytes));
    ASSERT_GE(r.chunk_indexes().size(), 8u);
    ReadOptions off;
    off.prefetch = false;
    auto expected = read_all(r, off);
    ASSERT_EQ(expected.size(), 48u);
    for (int depth : {1, 2, 3, 8}) {
      ReadOptions q;
      q.prefetch_depth = depth;
      for (int repeat = 0; repeat < 2; ++repeat) {  // buffer sets are reused across reads
        auto got = read_all(r, q);
        ASSERT_EQ(got.size(), expected.size()) << depth;
        for (size_t i = 0; i < got.size(); ++i) {
          ASSERT_EQ(got[i].log_time, expected[i].log_time);
          ASSERT_EQ(got[i].data, expected[i].data) << "depth " << depth << " message " << i;
        }
      }
    }
  }
}

TEST(McapReader, OverlappingChunksAreMergedByLogTime) {
  std::string bytes;
  WriterOptions o;
  o.chunk_size = 1;  // every message its own chunk
  McapWriter w(std::make_unique<StringSink>(&bytes), o);
  uint16_t ch = add_ros2_channel(w, "/task/prompt", "std_msgs/msg/String");
  for (uint64_t t : {50, 10, 40, 20, 30}) {
    auto m = encode(msg::String{std::to_string(t)});
    w.write_message(ch, t, t, m.data(), m.size());
  }
  w.close();
  McapReader r(memory_source(bytes));
  std::vector<uint64_t> times;
  for (const auto& m : read_all(r)) times.push_back(m.log_time);
  EXPECT_EQ(times, (std::vector<uint64_t>{10, 20, 30, 40, 50}));
  ReadOptions file_order;
  file_order.order = ReadOptions::Order::File;
  times.clear();
  for (const auto& m : read_all(r, file_order)) times.push_back(m.log_time);
  EXPECT_EQ(times, (std::vector<uint64_t>{50, 10, 40, 20, 30}));
}

TEST(McapWriter, SummaryHasStatisticsIndexesAndOffsets) {
  WriterOptions o;
  o.chunk_size = 4096;
  size_t written = 0;
  std::string bytes = write_file(o, 20, &written);
  McapReader r(memory_source(bytes));
  ASSERT_TRUE(r.statistics().has_value());
  const Statistics& s = *r.statistics();
  EXPECT_EQ(s.message_count, written);
  EXPECT_EQ(s.channel_count, r.channels().size());
  EXPECT_EQ(s.schema_count, r.schemas().size());
  EXPECT_EQ(s.chunk_count, r.chunk_indexes().size());
  EXPECT_EQ(s.metadata_count, 1u);
  EXPECT_EQ(s.attachment_count, 1u);
  EXPECT_EQ(s.message_start_time, 1'000'000'000ull);
  uint64_t sum = 0;
  for (const auto& [id, n] : s.channel_message_counts) {
    EXPECT_EQ(n, 20u) << r.channels().at(id).topic;
    sum += n;
  }
  EXPECT_EQ(sum, written);
  // Walk the summary offsets: each points at a run of records of its opcode.
  const uint8_t* d = reinterpret_cast<const uint8_t*>(bytes.data());
  const size_t footer = bytes.size() - 8 - kFooterRecord;
  Footer f = parse_footer(d + footer + 9, 20, footer + 9);
  ASSERT_GT(f.summary_offset_start, f.summary_start);
  std::set<uint8_t> groups;
  for (uint64_t at = f.summary_offset_start; at < footer;) {
    ASSERT_EQ(d[at], static_cast<uint8_t>(Op::SummaryOffset));
    uint64_t len;
    std::memcpy(&len, d + at + 1, 8);
    SummaryOffset so = parse_summary_offset(d + at + 9, len, at + 9);
    groups.insert(so.group_opcode);
    for (uint64_t g = so.group_start; g < so.group_start + so.group_length;) {
      ASSERT_EQ(d[g], so.group_opcode);
      uint64_t glen;
      std::memcpy(&glen, d + g + 1, 8);
      g += 9 + glen;
    }
    at += 9 + len;
  }
  EXPECT_EQ(groups, (std::set<uint8_t>{0x03, 0x04, 0x0B, 0x08, 0x0A, 0x0D}));
  // Footer CRC as the spec defines it.
  EXPECT_EQ(f.summary_crc, crc32(d + f.summary_start, footer + 9 + 16 - f.summary_start));
  EXPECT_EQ(std::memcmp(d + bytes.size() - 8, kMcapMagic, 8), 0);
}

TEST(McapWriter, SchemaIsTheFullRos2msgTextAndChannelsAreCdr) {
  std::string bytes = write_file({}, 1);
  McapReader r(memory_source(bytes));
  bool found = false;
  for (const auto& [id, s] : r.schemas()) {
    EXPECT_EQ(s.encoding, "ros2msg");
    EXPECT_EQ(s.data, ros2msg_schema(s.name));
    found = found || s.name == "sensvla_msgs/msg/LoaderCommand";
  }
  EXPECT_TRUE(found);
  for (const auto& [id, c] : r.channels()) EXPECT_EQ(c.message_encoding, "cdr");
}

TEST(McapWriter, FileOutputIsAtomic) {
  sensvla::testing::TempDir dir;
  const std::string path = dir.file("out.mcap");
  {
    McapWriter w(path);
    uint16_t ch = add_ros2_channel(w, "/task/prompt", "std_msgs/msg/String");
    auto m = encode(msg::String{"dig"});
    w.write_message(ch, 1, 1, m.data(), m.size());
    // Destroyed without close(): abandoned, nothing under the target name.
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 0);
  {
    McapWriter w(path);
    uint16_t ch = add_ros2_channel(w, "/task/prompt", "std_msgs/msg/String");
    auto m = encode(msg::String{"dig"});
    w.write_message(ch, 1, 1, m.data(), m.size());
    w.close();
  }
  auto r = McapReader::open(path);
  EXPECT_EQ(read_all(*r).size(), 1u);
}

TEST(McapWriter, RejectsUnknownChannelAndSchema) {
  std::string bytes;
  McapWriter w(std::make_unique<StringSink>(&bytes));
  EXPECT_THROW(w.write_message(3, 0, 0, "x", 1), Error);
  EXPECT_THROW(w.add_channel(9, "/t", "cdr"), Error);
}

std::shared_ptr<const ByteBuffer> buffer_of(size_t n, uint8_t fill) {
  auto b = std::make_shared<ByteBuffer>();
  b->resize(n);
  std::memset(b->data(), fill, n);
  return b;
}

TEST(ChunkCache, StaysWithinItsByteBoundEvictingTheLeastRecentlyUsed) {
  ChunkCache cache(1000);
  cache.insert("a.mcap", 1, 0, buffer_of(400, 1));
  cache.insert("a.mcap", 1, 400, buffer_of(400, 2));
  ASSERT_TRUE(cache.find("a.mcap", 1, 0));  // now the most recently used
  auto held = cache.find("a.mcap", 1, 400);
  ASSERT_TRUE(held);
  ASSERT_TRUE(cache.find("a.mcap", 1, 0));
  cache.insert("a.mcap", 1, 800, buffer_of(400, 3));  // 1200 > 1000: evicts offset 400
  auto s = cache.stats();
  EXPECT_EQ(s.bytes, 800u);
  EXPECT_EQ(s.entries, 2u);
  EXPECT_EQ(s.evictions, 1u);
  EXPECT_FALSE(cache.find("a.mcap", 1, 400));
  EXPECT_TRUE(cache.find("a.mcap", 1, 0));
  EXPECT_TRUE(cache.find("a.mcap", 1, 800));
  // An evicted entry stays valid for whoever still holds it.
  EXPECT_EQ(held->size(), 400u);
  EXPECT_EQ(held->data()[399], 2);
  // Other file, other size: other keys.
  EXPECT_FALSE(cache.find("b.mcap", 1, 0));
  EXPECT_FALSE(cache.find("a.mcap", 2, 0));
  // Larger than the whole bound: not kept, nothing evicted for it.
  cache.insert("a.mcap", 1, 1200, buffer_of(1001, 4));
  EXPECT_FALSE(cache.find("a.mcap", 1, 1200));
  EXPECT_EQ(cache.stats().bytes, 800u);
  // Re-inserting a key replaces it without counting its bytes twice.
  cache.insert("a.mcap", 1, 0, buffer_of(300, 5));
  EXPECT_EQ(cache.stats().bytes, 700u);
  EXPECT_EQ(cache.find("a.mcap", 1, 0)->data()[0], 5);
  for (int i = 0; i < 50; ++i) {
    cache.insert("c.mcap", 9, static_cast<uint64_t>(i), buffer_of(static_cast<size_t>(37 * (i % 7) + 1), 6));
    EXPECT_LE(cache.stats().bytes, 1000u);
  }
}

// Readers sharing a cache read exactly what an uncached reader reads, for
// every compression; the second reader finds the first one's chunks.
TEST(McapReader, SharedChunkCacheGivesTheSameMessages) {
  for (Compression c : {Compression::Zstd, Compression::Lz4, Compression::None}) {
    WriterOptions o;
    o.compression = c;
    o.chunk_size = 2048;
    const std::string bytes = write_file(o, 50);
    McapReader plain(memory_source(bytes));
    ReadOptions q;
    q.start_time = 1'000'000'000ull + 10 * 10'000'000ull;
    q.end_time = 1'000'000'000ull + 30 * 10'000'000ull;
    q.topics = {"/vehicle/command", "/sensors/lidar_front/points"};
    const auto expected = read_all(plain, q), everything = read_all(plain);
    ASSERT_GT(expected.size(), 10u);
    auto cache = std::make_shared<ChunkCache>(64 << 20);
    ReaderOptions ro;
    ro.chunk_cache = cache;
    McapReader first(memory_source(bytes), ro), second(memory_source(bytes), ro);
    for (McapReader* r : {&first, &second, &first}) {
      const auto got = read_all(*r, q);
      ASSERT_EQ(got.size(), expected.size());
      for (size_t i = 0; i < got.size(); ++i) {
        EXPECT_EQ(got[i].topic, expected[i].topic);
        EXPECT_EQ(got[i].log_time, expected[i].log_time);
        EXPECT_EQ(got[i].data, expected[i].data) << "message " << i;
      }
    }
    const auto ranged = cache->stats();  // the first read decompressed, the other two found
    if (c != Compression::None) {
      EXPECT_GT(ranged.misses, 1u);
      EXPECT_EQ(ranged.hits, 2 * ranged.misses);
    }
    const auto all = read_all(second);
    ASSERT_EQ(all.size(), everything.size());
    for (size_t i = 0; i < all.size(); ++i) EXPECT_EQ(all[i].data, everything[i].data);
    const auto s = cache->stats();
    if (c == Compression::None) {
      EXPECT_EQ(s.hits + s.misses, 0u);  // stored chunks are views of the file
    } else {
      EXPECT_EQ(s.entries, plain.chunk_indexes().size());
    }
  }
}

// A chunk whose CRC does not match is reported on every read and never
// enters the cache; its neighbours are cached as usual.
TEST(McapReader, DamagedChunkIsNotCached) {
  WriterOptions o;
  o.chunk_size = 2048;
  std::string bytes = write_file(o, 50);
  ChunkIndex victim;
  {
    McapReader r(memory_source(bytes));
    ASSERT_GT(r.chunk_indexes().size(), 4u);
    victim = r.chunk_indexes()[2];
  }
  // Flip a byte of the stored CRC (the chunk header's uncompressed_crc
  // follows start, end and uncompressed_size): the data still decompresses.
  const size_t crc_at = victim.chunk_start_offset + 9 + 8 + 8 + 8;
  bytes[crc_at] = static_cast<char>(bytes[crc_at] ^ 0x5a);
  auto cache = std::make_shared<ChunkCache>(64 << 20);
  ReaderOptions ro;
  ro.chunk_cache = cache;
  McapReader r(memory_source(bytes), ro);
  McapReader plain(memory_source(bytes));
  const auto expected = read_all(plain);
  for (int round = 0; round < 2; ++round) {
    const size_t problems = r.problems().size();
    const auto got = read_all(r);
    ASSERT_EQ(got.size(), expected.size());
    for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].data, expected[i].data);
    ASSERT_EQ(r.problems().size(), problems + 1) << "round " << round;
    EXPECT_NE(r.problems().back().message.find("CRC mismatch"), std::string::npos) << r.problems().back().message;
  }
  EXPECT_EQ(cache->stats().entries, r.chunk_indexes().size() - 1);
}

}  // namespace
}  // namespace sensvla::io
