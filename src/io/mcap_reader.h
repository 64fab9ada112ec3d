// MCAP reader over a ByteSource (normally a memory-mapped file).
//
// Opening parses the header and, when the file ends with a valid footer, the
// summary section (schemas, channels, statistics, chunk/metadata/attachment
// indexes). With chunk indexes in the summary, reads are indexed: a
// time-range read touches only overlapping chunks and a topic filter reads
// only the chunks whose message indexes name a wanted channel. Without them
// (no summary, summary damaged, no chunk indexes: typical of a recording cut
// short) the reader scans the data section once at open and builds the same
// index from the chunk and message records it finds.
//
// Damage that still leaves data readable is not an exception: it is reported
// as a Problem (file offset + one-line message) through the callback and
// kept in problems(), and reading carries on with everything before and
// around it. Unrecoverable input (not MCAP at all, no header) throws BadInput.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "io/compression.h"
#include "io/mcap_records.h"
#include "io/sources.h"

namespace sensvla::io {

class ChunkCache;

struct Problem {
  uint64_t offset = 0;  // absolute file offset of the damaged record or field
  std::string message;
};
using ProblemCallback = std::function<void(const Problem&)>;

struct ReaderOptions {
  bool verify_crcs = true;      // chunk, summary and attachment CRCs (when non-zero)
  bool force_linear_scan = false;  // ignore the summary (tests, `inspect --scan`)
  ProblemCallback on_problem;   // optional; problems() collects them either way
  // Optional, shared between readers: compressed chunks are looked up here
  // before they are decompressed, and added once their CRC has been checked
  // (chunk_cache.h). Stored chunks are views of the file and bypass it.
  std::shared_ptr<ChunkCache> chunk_cache;
};

struct MessageView {
  const Channel* channel = nullptr;
  const Schema* schema = nullptr;  // null when the channel has schema id 0
  uint32_t sequence = 0;
  uint64_t log_time = 0, publish_time = 0;
  const uint8_t* data = nullptr;  // valid only during the callback
  size_t size = 0;
  // File offset where the message's bytes end (for a compressed chunk: the
  // end of the whole chunk). Any prefix of the file at least this long still
  // yields the message.
  uint64_t end_offset = 0;
};

struct ReadOptions {
  uint64_t start_time = 0;                                     // inclusive
  uint64_t end_time = std::numeric_limits<uint64_t>::max();   // inclusive
  std::vector<std::string> topics;                             // empty: every topic
  // LogTime: ascending log_time (ties in file order), merging chunks whose
  // time ranges overlap. File: the order of the records on disk.
  enum class Order { LogTime, File } order = Order::LogTime;
  // Decompress (and CRC-check) the next chunk groups on other threads while
  // the callback runs on this one; used only for groups of >= 1 MiB.
  bool prefetch = true;
  // Groups in flight at once, each on its own thread: decompression, not the
  // callback, is the cost of a topic read, so two keep both cores busy.
  int prefetch_depth = 2;
};

class McapReader {
 public:
  explicit McapReader(std::shared_ptr<ByteSource> source, ReaderOptions options = {});
  static std::unique_ptr<McapReader> open(const std::string& path, ReaderOptions options = {});

  const Header& header() const { return header_; }
  // True when reads use the summary's chunk indexes.
  bool indexed() const { return indexed_; }
  bool has_summary() const { return has_summary_; }
  const std::map<uint16_t, Schema>& schemas() const { return schemas_; }
  const std::map<uint16_t, Channel>& channels() const { return channels_; }
  // Statistics record of the summary, if the file has one.
  const std::optional<Statistics>& statistics() const { return statistics_; }
  // Chunks known to the reader (from the summary, or found by the scan).
  const std::vector<ChunkIndex>& chunk_indexes() const { return chunks_; }
  std::vector<Metadata> metadata();
  std::vector<Attachment> attachments();
  const std::vector<Problem>& problems() const { return problems_; }
  const ByteSource& source() const { return *source_; }

  // Calls fn for each selected message; returns how many.
  size_t read_messages(const ReadOptions& options, const std::function<void(const MessageView&)>& fn);

 private:
  struct Unit;   // a chunk or a top-level message, the granule of reading
  struct Entry;  // one selected message inside a unit
  void report(uint64_t offset, const std::string& message);
  bool read_summary();
  void scan_data_section();
  void scan_chunk_tail(uint64_t offset, const uint8_t* content, size_t available);
  void add_schema(Schema s);
  void add_channel(Channel c);
  struct LoadedChunk {
    bool ok = false;
    const uint8_t* records = nullptr;
    size_t size = 0;
    std::shared_ptr<const ByteBuffer> held;  // the cached records `records` points into
    std::string problem;  // why not ok; reported at the chunk's offset
  };
  // Decompresses (or views) the records of chunks_[index]. Touches no
  // reader state, so it may run on the prefetch thread.
  LoadedChunk load_chunk(size_t index, ByteBuffer* buffer) const;
  // Decompresses the chunk's records into *into and checks their CRC;
  // false with *problem set when either fails.
  bool decompress_checked(const ChunkHeader& h, ByteBuffer* into, std::string* problem) const;
  void collect_chunk(size_t index, const uint8_t* records, size_t size, const ReadOptions& options,
                     const std::vector<char>& wanted, bool use_indexes, std::vector<Entry>* out);
  bool wanted_channel(uint16_t id, const ReadOptions& options, std::vector<char>* wanted);

  std::shared_ptr<ByteSource> source_;
  ReaderOptions options_;
  const uint8_t* data_ = nullptr;
  uint64_t size_ = 0;
  Header header_;
  bool indexed_ = false, has_summary_ = false;
  uint64_t data_start_ = 0;  // first record after the Header
  uint64_t data_end_ = 0;    // end of the data section (scan limit)
  std::map<uint16_t, Schema> schemas_;
  std::map<uint16_t, Channel> channels_;
  std::optional<Statistics> statistics_;
  std::vector<ChunkIndex> chunks_;
  std::vector<char> chunk_partial_;  // by chunk: records cut short by EOF (stored chunks only)
  std::vector<uint64_t> loose_messages_;  // offsets of top-level Message records (scan)
  std::vector<uint64_t> metadata_offsets_, attachment_offsets_;
  std::vector<Problem> problems_;
  // Decompression buffer sets (the group being consumed + those in flight),
  // reused across reads.
  std::vector<std::vector<ByteBuffer>> buffer_sets_;
};

}  // namespace sensvla::io
