// Encoding and bounds-checked parsing of MCAP records. Field order and widths
// follow the MCAP specification, format version 0; see mcap_records.h for the
// primitive layouts.
#include "io/mcap_records.h"

#include <cstring>

#include "io/crc32.h"

namespace sensvla::io {

const char* op_name(uint8_t opcode) {
  static const char* const names[] = {"Invalid",         "Header",     "Footer",        "Schema",
                                      "Channel",         "Message",    "Chunk",         "MessageIndex",
                                      "ChunkIndex",      "Attachment", "AttachmentIndex", "Statistics",
                                      "Metadata",        "MetadataIndex", "SummaryOffset", "DataEnd"};
  return opcode < sizeof(names) / sizeof(names[0]) ? names[opcode] : "unknown";
}

// ---- parsing -------------------------------------------------------------

void FieldReader::fail(const char* field, const std::string& what) const {
  throw_bad_input(std::string("MCAP ") + record_ + " record at offset " + std::to_string(base_) + ": field '" +
                  field + "' at offset " + std::to_string(base_ + at_) + ": " + what);
}

const uint8_t* FieldReader::take(uint64_t n, const char* field) {
  if (n > size_ - at_) {
    fail(field, "needs " + std::to_string(n) + " bytes, record has " + std::to_string(size_ - at_) + " left");
  }
  const uint8_t* p = data_ + at_;
  at_ += static_cast<size_t>(n);
  return p;
}

uint8_t FieldReader::u8(const char* field) { return *take(1, field); }
uint16_t FieldReader::u16(const char* field) {
  uint16_t v;
  std::memcpy(&v, take(2, field), 2);
  return v;
}
uint32_t FieldReader::u32(const char* field) {
  uint32_t v;
  std::memcpy(&v, take(4, field), 4);
  return v;
}
uint64_t FieldReader::u64(const char* field) {
  uint64_t v;
  std::memcpy(&v, take(8, field), 8);
  return v;
}
std::string FieldReader::string(const char* field) {
  uint32_t n = u32(field);
  const uint8_t* p = take(n, field);
  return std::string(reinterpret_cast<const char*>(p), n);
}
std::string FieldReader::bytes32(const char* field) { return string(field); }

StringMap FieldReader::string_map(const char* field) {
  uint32_t n = u32(field);
  const uint8_t* p = take(n, field);
  FieldReader inner(p, n, base_ + (p - data_), record_);
  StringMap m;
  while (inner.remaining() > 0) {
    std::string key = inner.string(field);
    m[key] = inner.string(field);
  }
  return m;
}

namespace {

// Reads a map<u16, u64> (channel message counts, message index offsets).
std::map<uint16_t, uint64_t> id_map(FieldReader& r, const char* field, uint64_t base, const char* record) {
  uint32_t n = r.u32(field);
  size_t start = r.position();
  const uint8_t* p = r.take(n, field);
  FieldReader inner(p, n, base + start, record);
  std::map<uint16_t, uint64_t> m;
  while (inner.remaining() > 0) {
    uint16_t key = inner.u16(field);
    m[key] = inner.u64(field);
  }
  return m;
}

}  // namespace

Header parse_header(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "Header");
  Header h;
  h.profile = r.string("profile");
  h.library = r.string("library");
  return h;
}

Footer parse_footer(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "Footer");
  Footer f;
  f.summary_start = r.u64("summary_start");
  f.summary_offset_start = r.u64("summary_offset_start");
  f.summary_crc = r.u32("summary_crc");
  return f;
}

Schema parse_schema(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "Schema");
  Schema s;
  s.id = r.u16("id");
  s.name = r.string("name");
  s.encoding = r.string("encoding");
  s.data = r.bytes32("data");
  return s;
}

Channel parse_channel(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "Channel");
  Channel c;
  c.id = r.u16("id");
  c.schema_id = r.u16("schema_id");
  c.topic = r.string("topic");
  c.message_encoding = r.string("message_encoding");
  c.metadata = r.string_map("metadata");
  return c;
}

MessageHeader parse_message_header(const uint8_t* p, size_t n, uint64_t offset) {
  if (n < kMessageHeaderSize) {
    FieldReader(p, n, offset, "Message").fail("log_time", "record of " + std::to_string(n) + " bytes is too short");
  }
  MessageHeader m;
  std::memcpy(&m.channel_id, p, 2);
  std::memcpy(&m.sequence, p + 2, 4);
  std::memcpy(&m.log_time, p + 6, 8);
  std::memcpy(&m.publish_time, p + 14, 8);
  return m;
}

ChunkHeader parse_chunk_header(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "Chunk");
  ChunkHeader c;
  c.message_start_time = r.u64("message_start_time");
  c.message_end_time = r.u64("message_end_time");
  c.uncompressed_size = r.u64("uncompressed_size");
  c.uncompressed_crc = r.u32("uncompressed_crc");
  c.compression = r.string("compression");
  c.records_size = r.u64("records");
  c.records_offset = offset + r.position();
  return c;
}

MessageIndex parse_message_index(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "MessageIndex");
  MessageIndex m;
  m.channel_id = r.u16("channel_id");
  uint32_t bytes = r.u32("records");
  if (bytes % 16 != 0) r.fail("records", "byte length " + std::to_string(bytes) + " is not a multiple of 16");
  const uint8_t* q = r.take(bytes, "records");
  m.records.resize(bytes / 16);
  for (size_t i = 0; i < m.records.size(); ++i) {
    std::memcpy(&m.records[i].first, q + 16 * i, 8);
    std::memcpy(&m.records[i].second, q + 16 * i + 8, 8);
  }
  return m;
}

ChunkIndex parse_chunk_index(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "ChunkIndex");
  ChunkIndex c;
  c.message_start_time = r.u64("message_start_time");
  c.message_end_time = r.u64("message_end_time");
  c.chunk_start_offset = r.u64("chunk_start_offset");
  c.chunk_length = r.u64("chunk_length");
  c.message_index_offsets = id_map(r, "message_index_offsets", offset, "ChunkIndex");
  c.message_index_length = r.u64("message_index_length");
  c.compression = r.string("compression");
  c.compressed_size = r.u64("compressed_size");
  c.uncompressed_size = r.u64("uncompressed_size");
  return c;
}

Attachment parse_attachment(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "Attachment");
  Attachment a;
  a.log_time = r.u64("log_time");
  a.create_time = r.u64("create_time");
  a.name = r.string("name");
  a.media_type = r.string("media_type");
  uint64_t size = r.u64("data");
  const uint8_t* d = r.take(size, "data");
  a.data.assign(reinterpret_cast<const char*>(d), size);
  size_t crc_at = r.position();
  a.crc = r.u32("crc");
  if (a.crc != 0 && crc32(p, crc_at) != a.crc) {
    r.fail("crc", "CRC mismatch: stored " + std::to_string(a.crc) + ", computed " + std::to_string(crc32(p, crc_at)));
  }
  return a;
}

AttachmentIndex parse_attachment_index(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "AttachmentIndex");
  AttachmentIndex a;
  a.offset = r.u64("offset");
  a.length = r.u64("length");
  a.log_time = r.u64("log_time");
  a.create_time = r.u64("create_time");
  a.data_size = r.u64("data_size");
  a.name = r.string("name");
  a.media_type = r.string("media_type");
  return a;
}

Statistics parse_statistics(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "Statistics");
  Statistics s;
  s.message_count = r.u64("message_count");
  s.schema_count = r.u16("schema_count");
  s.channel_count = r.u32("channel_count");
  s.attachment_count = r.u32("attachment_count");
  s.metadata_count = r.u32("metadata_count");
  s.chunk_count = r.u32("chunk_count");
  s.message_start_time = r.u64("message_start_time");
  s.message_end_time = r.u64("message_end_time");
  s.channel_message_counts = id_map(r, "channel_message_counts", offset, "Statistics");
  return s;
}

Metadata parse_metadata(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "Metadata");
  Metadata m;
  m.name = r.string("name");
  m.metadata = r.string_map("metadata");
  return m;
}

MetadataIndex parse_metadata_index(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "MetadataIndex");
  MetadataIndex m;
  m.offset = r.u64("offset");
  m.length = r.u64("length");
  m.name = r.string("name");
  return m;
}

SummaryOffset parse_summary_offset(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "SummaryOffset");
  SummaryOffset s;
  s.group_opcode = r.u8("group_opcode");
  s.group_start = r.u64("group_start");
  s.group_length = r.u64("group_length");
  return s;
}

uint32_t parse_data_end(const uint8_t* p, size_t n, uint64_t offset) {
  FieldReader r(p, n, offset, "DataEnd");
  return r.u32("data_section_crc");
}

// ---- building ------------------------------------------------------------

void RecordBuilder::raw(const void* data, size_t n) {
  const auto* p = static_cast<const uint8_t*>(data);
  out_->insert(out_->end(), p, p + n);
}

void RecordBuilder::begin(Op op) {
  record_start_ = out_->size();
  u8(static_cast<uint8_t>(op));
  u64(0);
}

void RecordBuilder::end() {
  uint64_t length = out_->size() - record_start_ - kRecordPrefix;
  std::memcpy(out_->data() + record_start_ + 1, &length, 8);
}

void RecordBuilder::string(const std::string& s) { bytes32(s.data(), s.size()); }

void RecordBuilder::bytes32(const void* data, size_t n) {
  if (n > UINT32_MAX) throw_bad_input("MCAP string or bytes field of " + std::to_string(n) + " bytes exceeds 4 GiB");
  u32(static_cast<uint32_t>(n));
  raw(data, n);
}

void RecordBuilder::string_map(const StringMap& m) {
  size_t at = out_->size();
  u32(0);
  for (const auto& [k, v] : m) {
    string(k);
    string(v);
  }
  uint32_t bytes = static_cast<uint32_t>(out_->size() - at - 4);
  std::memcpy(out_->data() + at, &bytes, 4);
}

namespace {

void id_map(RecordBuilder& b, const std::map<uint16_t, uint64_t>& m) {
  b.u32(static_cast<uint32_t>(m.size() * 10));
  for (const auto& [k, v] : m) {
    b.u16(k);
    b.u64(v);
  }
}

}  // namespace

void build_header(RecordBuilder& b, const Header& h) {
  b.begin(Op::Header);
  b.string(h.profile);
  b.string(h.library);
  b.end();
}

void build_footer(RecordBuilder& b, const Footer& f) {
  b.begin(Op::Footer);
  b.u64(f.summary_start);
  b.u64(f.summary_offset_start);
  b.u32(f.summary_crc);
  b.end();
}

void build_schema(RecordBuilder& b, const Schema& s) {
  b.begin(Op::Schema);
  b.u16(s.id);
  b.string(s.name);
  b.string(s.encoding);
  b.bytes32(s.data.data(), s.data.size());
  b.end();
}

void build_channel(RecordBuilder& b, const Channel& c) {
  b.begin(Op::Channel);
  b.u16(c.id);
  b.u16(c.schema_id);
  b.string(c.topic);
  b.string(c.message_encoding);
  b.string_map(c.metadata);
  b.end();
}

void build_message(RecordBuilder& b, const MessageHeader& m, const void* data, size_t size) {
  b.begin(Op::Message);
  b.u16(m.channel_id);
  b.u32(m.sequence);
  b.u64(m.log_time);
  b.u64(m.publish_time);
  b.raw(data, size);
  b.end();
}

void build_message_index(RecordBuilder& b, const MessageIndex& m) {
  b.begin(Op::MessageIndex);
  b.u16(m.channel_id);
  b.u32(static_cast<uint32_t>(m.records.size() * 16));
  for (const auto& [time, offset] : m.records) {
    b.u64(time);
    b.u64(offset);
  }
  b.end();
}

void build_chunk_index(RecordBuilder& b, const ChunkIndex& c) {
  b.begin(Op::ChunkIndex);
  b.u64(c.message_start_time);
  b.u64(c.message_end_time);
  b.u64(c.chunk_start_offset);
  b.u64(c.chunk_length);
  id_map(b, c.message_index_offsets);
  b.u64(c.message_index_length);
  b.string(c.compression);
  b.u64(c.compressed_size);
  b.u64(c.uncompressed_size);
  b.end();
}

void build_attachment(RecordBuilder& b, const Attachment& a, bool with_crc) {
  b.begin(Op::Attachment);
  size_t content = b.buffer().size();
  b.u64(a.log_time);
  b.u64(a.create_time);
  b.string(a.name);
  b.string(a.media_type);
  b.u64(a.data.size());
  b.raw(a.data.data(), a.data.size());
  b.u32(with_crc ? crc32(b.buffer().data() + content, b.buffer().size() - content) : 0);
  b.end();
}

void build_attachment_index(RecordBuilder& b, const AttachmentIndex& a) {
  b.begin(Op::AttachmentIndex);
  b.u64(a.offset);
  b.u64(a.length);
  b.u64(a.log_time);
  b.u64(a.create_time);
  b.u64(a.data_size);
  b.string(a.name);
  b.string(a.media_type);
  b.end();
}

void build_statistics(RecordBuilder& b, const Statistics& s) {
  b.begin(Op::Statistics);
  b.u64(s.message_count);
  b.u16(s.schema_count);
  b.u32(s.channel_count);
  b.u32(s.attachment_count);
  b.u32(s.metadata_count);
  b.u32(s.chunk_count);
  b.u64(s.message_start_time);
  b.u64(s.message_end_time);
  id_map(b, s.channel_message_counts);
  b.end();
}

void build_metadata(RecordBuilder& b, const Metadata& m) {
  b.begin(Op::Metadata);
  b.string(m.name);
  b.string_map(m.metadata);
  b.end();
}

void build_metadata_index(RecordBuilder& b, const MetadataIndex& m) {
  b.begin(Op::MetadataIndex);
  b.u64(m.offset);
  b.u64(m.length);
  b.string(m.name);
  b.end();
}

void build_summary_offset(RecordBuilder& b, const SummaryOffset& s) {
  b.begin(Op::SummaryOffset);
  b.u8(s.group_opcode);
  b.u64(s.group_start);
  b.u64(s.group_length);
  b.end();
}

void build_data_end(RecordBuilder& b, uint32_t data_crc) {
  b.begin(Op::DataEnd);
  b.u32(data_crc);
  b.end();
}

}  // namespace sensvla::io
