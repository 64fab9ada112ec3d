// Streaming MCAP writer (format version 0).
//
// File layout produced, with the default options:
//   magic  Header(profile "ros2")
//   { Schema | Channel | Metadata | Attachment |
//     Chunk(compressed Message records) MessageIndex* }*      (data section)
//   DataEnd(crc of every byte before it)
//   Schema* Channel* Statistics ChunkIndex* AttachmentIndex* MetadataIndex*
//   SummaryOffset*                                            (summary)
//   Footer(summary_start, summary_offset_start, summary crc)  magic
// Schemas and channels are written at the top level when added, so a reader
// scanning a file cut short still knows every channel before its messages.
// Output goes through a Sink; with a file sink nothing appears under the
// target name until close() succeeds.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "io/compression.h"
#include "io/mcap_records.h"
#include "io/sources.h"

namespace sensvla::io {

struct WriterOptions {
  std::string profile = "ros2";
  std::string library = std::string("sensvla ") + SENSVLA_VERSION;
  bool chunked = true;  // false: Message records at the top level, no chunks or message indexes
  Compression compression = Compression::Zstd;
  int zstd_level = 1;   // fastest level: recording must keep up with the sensors
  // A chunk is closed once its uncompressed records reach this size; 4 MiB
  // holds a few lidar sweeps, so a time-range read decompresses little extra.
  uint64_t chunk_size = 4 << 20;
  bool message_indexes = true;
  bool summary = true;  // false: Footer with summary_start = 0 (like a stream cut short)
  bool crcs = true;     // chunk, data section, summary and attachment CRCs
};

class McapWriter {
 public:
  McapWriter(std::unique_ptr<Sink> sink, WriterOptions options = {});
  // Writes to `path` atomically (temporary file renamed on close()).
  McapWriter(const std::string& path, WriterOptions options = {});
  // Without close() the output is abandoned: a file sink removes its temporary.
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  // Returns the id of an identical schema if one was added already.
  uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data);
  uint16_t add_channel(uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                       const StringMap& metadata = {});
  // Sequence numbers count per channel from 0.
  void write_message(uint16_t channel_id, uint64_t log_time, uint64_t publish_time, const void* data, size_t size);
  void write_message(const MessageHeader& header, const void* data, size_t size);
  void write_metadata(const Metadata& metadata);
  void write_attachment(const Attachment& attachment);
  // Flushes the open chunk, writes the summary and footer, commits the sink.
  void close();

  uint64_t bytes_written() const { return offset_; }
  uint64_t message_count() const { return stats_.message_count; }

 private:
  void emit(const void* data, size_t size);
  void emit_buffer(std::vector<uint8_t>& buffer);  // emits and clears
  // Emits bytes of the data section whose CRC-32 the caller already has.
  void emit_with_crc(const void* data, size_t size, uint32_t crc);
  void flush_chunk();
  void write_summary();
  void check_channel(uint16_t channel_id) const;

  std::unique_ptr<Sink> sink_;
  WriterOptions options_;
  bool closed_ = false;
  uint64_t offset_ = 0;
  uint32_t data_crc_ = 0;
  bool in_summary_ = false;  // emit() feeds summary_crc_ instead of data_crc_
  uint32_t summary_crc_ = 0;

  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<uint32_t> next_sequence_;  // by channel id
  Statistics stats_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<AttachmentIndex> attachment_indexes_;
  std::vector<MetadataIndex> metadata_indexes_;

  // The open chunk: uncompressed Message records and, per channel id, the
  // (log_time, offset) of each.
  std::vector<uint8_t> chunk_;
  std::vector<MessageIndex> chunk_index_by_channel_;
  std::vector<uint16_t> chunk_channels_;  // ids with entries, in first-seen order
  uint64_t chunk_start_time_ = 0, chunk_end_time_ = 0;
  uint64_t largest_record_ = 0;  // bytes of the largest Message record so far, with slack
  std::vector<uint8_t> scratch_;
  ByteBuffer compressed_;
};

}  // namespace sensvla::io
