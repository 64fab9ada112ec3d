// MCAP writer: see mcap_writer.h for the layout. Every byte goes through
// emit(), which keeps the file offset (for indexes) and the running CRC of
// the data section (for DataEnd) in one place.
#include "io/mcap_writer.h"

#include <algorithm>
#include <cstring>

#include "core/error.h"
#include "io/crc32.h"

namespace sensvla::io {

McapWriter::McapWriter(std::unique_ptr<Sink> sink, WriterOptions options)
    : sink_(std::move(sink)), options_(std::move(options)) {
  emit(kMcapMagic, sizeof(kMcapMagic));
  RecordBuilder b(&scratch_);
  build_header(b, {options_.profile, options_.library});
  emit_buffer(scratch_);
}

McapWriter::McapWriter(const std::string& path, WriterOptions options)
    : McapWriter(file_sink(path), std::move(options)) {}

McapWriter::~McapWriter() = default;

void McapWriter::emit(const void* data, size_t size) {
  sink_->write(data, size);
  if (options_.crcs) {
    if (in_summary_) {
      summary_crc_ = crc32_update(summary_crc_, data, size);
    } else {
      data_crc_ = crc32_update(data_crc_, data, size);
    }
  }
  offset_ += size;
}

void McapWriter::emit_with_crc(const void* data, size_t size, uint32_t crc) {
  sink_->write(data, size);
  if (options_.crcs) data_crc_ = crc32_combine(data_crc_, crc, size);
  offset_ += size;
}

void McapWriter::emit_buffer(std::vector<uint8_t>& buffer) {
  emit(buffer.data(), buffer.size());
  buffer.clear();
}

uint16_t McapWriter::add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
  for (const auto& s : schemas_) {
    if (s.name == name && s.encoding == encoding && s.data == data) return s.id;
  }
  if (schemas_.size() >= UINT16_MAX - 1) throw_bad_input("MCAP writer: more than 65534 schemas");
  Schema s{static_cast<uint16_t>(schemas_.size() + 1), name, encoding, data};  // id 0 means "no schema"
  RecordBuilder b(&scratch_);
  build_schema(b, s);
  emit_buffer(scratch_);
  schemas_.push_back(std::move(s));
  return schemas_.back().id;
}

uint16_t McapWriter::add_channel(uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                                 const StringMap& metadata) {
  if (schema_id > schemas_.size()) {
    throw_bad_input("MCAP writer: channel '" + topic + "' refers to unknown schema id " + std::to_string(schema_id));
  }
  if (channels_.size() >= UINT16_MAX) throw_bad_input("MCAP writer: more than 65535 channels");
  Channel c{static_cast<uint16_t>(channels_.size()), schema_id, topic, message_encoding, metadata};
  RecordBuilder b(&scratch_);
  build_channel(b, c);
  emit_buffer(scratch_);
  channels_.push_back(std::move(c));
  next_sequence_.push_back(0);
  chunk_index_by_channel_.emplace_back();
  chunk_index_by_channel_.back().channel_id = channels_.back().id;
  return channels_.back().id;
}

void McapWriter::check_channel(uint16_t channel_id) const {
  if (closed_) throw_internal("MCAP writer: write after close()");
  if (channel_id >= channels_.size()) {
    throw_bad_input("MCAP writer: message for unknown channel id " + std::to_string(channel_id));
  }
}

void McapWriter::write_message(uint16_t channel_id, uint64_t log_time, uint64_t publish_time, const void* data,
                               size_t size) {
  check_channel(channel_id);
  write_message({channel_id, next_sequence_[channel_id], log_time, publish_time}, data, size);
}

void McapWriter::write_message(const MessageHeader& header, const void* data, size_t size) {
  check_channel(header.channel_id);
  next_sequence_[header.channel_id] = header.sequence + 1;
  if (stats_.message_count == 0) {
    stats_.message_start_time = stats_.message_end_time = header.log_time;
  }
  stats_.message_start_time = std::min(stats_.message_start_time, header.log_time);
  stats_.message_end_time = std::max(stats_.message_end_time, header.log_time);
  stats_.message_count++;
  stats_.channel_message_counts[header.channel_id]++;

  if (!options_.chunked) {
    RecordBuilder b(&scratch_);
    build_message(b, header, data, size);
    emit_buffer(scratch_);
    return;
  }
  if (chunk_.empty()) chunk_start_time_ = chunk_end_time_ = header.log_time;
  // A chunk is flushed at the first record that takes it to chunk_size, so
  // it never holds more than chunk_size plus its largest record: with that
  // much room the buffer is allocated (and its pages faulted in) once, not
  // again whenever a record outgrows the last reservation, copying the
  // chunk so far (page faults were ~1 % of a simulated sequence).
  largest_record_ = std::max<uint64_t>(largest_record_, size + 64);
  if (chunk_.capacity() < options_.chunk_size + largest_record_) chunk_.reserve(options_.chunk_size + 2 * largest_record_);
  chunk_start_time_ = std::min(chunk_start_time_, header.log_time);
  chunk_end_time_ = std::max(chunk_end_time_, header.log_time);
  MessageIndex& index = chunk_index_by_channel_[header.channel_id];
  if (index.records.empty()) chunk_channels_.push_back(header.channel_id);
  index.records.emplace_back(header.log_time, chunk_.size());
  RecordBuilder b(&chunk_);
  build_message(b, header, data, size);
  if (chunk_.size() >= options_.chunk_size) flush_chunk();
}

void McapWriter::flush_chunk() {
  if (chunk_.empty()) return;
  ChunkIndex ci;
  ci.message_start_time = chunk_start_time_;
  ci.message_end_time = chunk_end_time_;
  ci.chunk_start_offset = offset_;
  ci.compression = compression_name(options_.compression);
  ci.uncompressed_size = chunk_.size();
  const uint32_t crc = options_.crcs ? crc32(chunk_.data(), chunk_.size()) : 0;

  // Stored chunks are emitted straight from the chunk buffer, no copy.
  const uint8_t* records = chunk_.data();
  size_t records_size = chunk_.size();
  if (options_.compression != Compression::None) {
    compress(options_.compression, chunk_.data(), chunk_.size(), &compressed_, options_.zstd_level);
    records = compressed_.data();
    records_size = compressed_.size();
  }
  ci.compressed_size = records_size;

  // Chunk prefix: opcode, length, then the fields before the records.
  RecordBuilder b(&scratch_);
  b.begin(Op::Chunk);
  b.u64(ci.message_start_time);
  b.u64(ci.message_end_time);
  b.u64(ci.uncompressed_size);
  b.u32(crc);
  b.string(ci.compression);
  b.u64(records_size);
  uint64_t length = scratch_.size() - kRecordPrefix + records_size;
  std::memcpy(scratch_.data() + 1, &length, 8);
  emit_buffer(scratch_);
  // A stored chunk's records are the chunk bytes: their CRC is known.
  if (options_.compression == Compression::None && options_.crcs) {
    emit_with_crc(records, records_size, crc);
  } else {
    emit(records, records_size);
  }
  ci.chunk_length = offset_ - ci.chunk_start_offset;

  // One MessageIndex per channel, in channel id order, each sorted by time.
  const uint64_t indexes_start = offset_;
  std::sort(chunk_channels_.begin(), chunk_channels_.end());
  for (uint16_t id : chunk_channels_) {
    MessageIndex& index = chunk_index_by_channel_[id];
    if (options_.message_indexes) {
      auto by_time = [](const auto& a, const auto& b) { return a.first < b.first; };
      if (!std::is_sorted(index.records.begin(), index.records.end(), by_time)) {
        std::stable_sort(index.records.begin(), index.records.end(), by_time);
      }
      ci.message_index_offsets[id] = offset_;
      build_message_index(b, index);
      emit_buffer(scratch_);
    }
    index.records.clear();
  }
  ci.message_index_length = offset_ - indexes_start;
  chunk_channels_.clear();
  chunk_.clear();
  chunk_indexes_.push_back(std::move(ci));
  stats_.chunk_count++;
}

void McapWriter::write_metadata(const Metadata& metadata) {
  if (closed_) throw_internal("MCAP writer: write after close()");
  MetadataIndex index{offset_, 0, metadata.name};
  RecordBuilder b(&scratch_);
  build_metadata(b, metadata);
  index.length = scratch_.size();
  emit_buffer(scratch_);
  metadata_indexes_.push_back(std::move(index));
  stats_.metadata_count++;
}

void McapWriter::write_attachment(const Attachment& attachment) {
  if (closed_) throw_internal("MCAP writer: write after close()");
  AttachmentIndex index{offset_, 0, attachment.log_time, attachment.create_time, attachment.data.size(),
                        attachment.name, attachment.media_type};
  RecordBuilder b(&scratch_);
  build_attachment(b, attachment, options_.crcs);
  index.length = scratch_.size();
  emit_buffer(scratch_);
  attachment_indexes_.push_back(std::move(index));
  stats_.attachment_count++;
}

void McapWriter::write_summary() {
  stats_.schema_count = static_cast<uint16_t>(schemas_.size());
  stats_.channel_count = static_cast<uint32_t>(channels_.size());
  const uint64_t summary_start = offset_;
  in_summary_ = true;
  std::vector<SummaryOffset> groups;
  RecordBuilder b(&scratch_);
  // Each group is built in scratch_ and emitted as one block, so its start
  // and length are known for the SummaryOffset record.
  auto group = [&](Op op) {
    if (scratch_.empty()) return;
    groups.push_back({static_cast<uint8_t>(op), offset_, scratch_.size()});
    emit_buffer(scratch_);
  };
  for (const auto& s : schemas_) build_schema(b, s);
  group(Op::Schema);
  for (const auto& c : channels_) build_channel(b, c);
  group(Op::Channel);
  build_statistics(b, stats_);
  group(Op::Statistics);
  for (const auto& c : chunk_indexes_) build_chunk_index(b, c);
  group(Op::ChunkIndex);
  for (const auto& a : attachment_indexes_) build_attachment_index(b, a);
  group(Op::AttachmentIndex);
  for (const auto& m : metadata_indexes_) build_metadata_index(b, m);
  group(Op::MetadataIndex);

  const uint64_t summary_offset_start = offset_;
  for (const auto& g : groups) build_summary_offset(b, g);
  emit_buffer(scratch_);

  // The summary CRC covers every byte from summary_start through the
  // footer's summary_offset_start field; emit() has been accumulating it.
  build_footer(b, {summary_start, summary_offset_start, 0});
  uint32_t crc = 0;
  if (options_.crcs) {
    crc = crc32_update(summary_crc_, scratch_.data(), kRecordPrefix + 16);
  }
  std::memcpy(scratch_.data() + kRecordPrefix + 16, &crc, 4);
  emit_buffer(scratch_);
}

void McapWriter::close() {
  if (closed_) return;
  flush_chunk();
  RecordBuilder b(&scratch_);
  build_data_end(b, options_.crcs ? data_crc_ : 0);
  emit_buffer(scratch_);
  if (options_.summary) {
    write_summary();
  } else {
    build_footer(b, {0, 0, 0});
    emit_buffer(scratch_);
  }
  emit(kMcapMagic, sizeof(kMcapMagic));
  sink_->commit();
  closed_ = true;
}

}  // namespace sensvla::io
