// MCAP records (mcap.dev/spec, format version 0): opcodes, the in-memory form
// of each record, and their little-endian encoding and bounds-checked parsing.
//
// Every record on disk is   opcode:u8  length:u64  content[length].
// Primitive layouts inside content:
//   string  = u32 byte length + UTF-8 bytes
//   bytes   = u32 length + bytes (schema data), or u64 length (chunk records,
//             attachment data); message data runs to the end of the record
//   map     = u32 byte length of all entries + entries (key, value)
//   array   = u32 byte length of all entries + entries
// Parsers take the record content and throw McapFormatError (a BadInput
// error) naming the record, the field and the absolute file offset.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"

namespace sensvla::io {

inline constexpr uint8_t kMcapMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
inline constexpr size_t kRecordPrefix = 9;            // opcode + u64 length
inline constexpr size_t kFooterContent = 8 + 8 + 4;   // summary_start, summary_offset_start, summary_crc
inline constexpr size_t kFooterRecord = kRecordPrefix + kFooterContent;

enum class Op : uint8_t {
  Header = 0x01,
  Footer = 0x02,
  Schema = 0x03,
  Channel = 0x04,
  Message = 0x05,
  Chunk = 0x06,
  MessageIndex = 0x07,
  ChunkIndex = 0x08,
  Attachment = 0x09,
  AttachmentIndex = 0x0A,
  Statistics = 0x0B,
  Metadata = 0x0C,
  MetadataIndex = 0x0D,
  SummaryOffset = 0x0E,
  DataEnd = 0x0F,
};
const char* op_name(uint8_t opcode);

using StringMap = std::map<std::string, std::string>;

struct Header {
  std::string profile, library;
};
struct Footer {
  uint64_t summary_start = 0, summary_offset_start = 0;
  uint32_t summary_crc = 0;
};
struct Schema {
  uint16_t id = 0;
  std::string name, encoding;
  std::string data;  // the message definition text for ros2msg
};
struct Channel {
  uint16_t id = 0, schema_id = 0;
  std::string topic, message_encoding;
  StringMap metadata;
};
// A message as parsed in place: `data` points into the file or chunk buffer.
struct MessageHeader {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time = 0, publish_time = 0;
};
inline constexpr size_t kMessageHeaderSize = 2 + 4 + 8 + 8;
struct ChunkHeader {
  uint64_t message_start_time = 0, message_end_time = 0, uncompressed_size = 0;
  uint32_t uncompressed_crc = 0;
  std::string compression;
  uint64_t records_offset = 0;  // absolute file offset of the (compressed) records
  uint64_t records_size = 0;
};
struct MessageIndex {
  uint16_t channel_id = 0;
  std::vector<std::pair<uint64_t, uint64_t>> records;  // (log_time, offset in uncompressed chunk)
};
struct ChunkIndex {
  uint64_t message_start_time = 0, message_end_time = 0;
  uint64_t chunk_start_offset = 0, chunk_length = 0;
  std::map<uint16_t, uint64_t> message_index_offsets;
  uint64_t message_index_length = 0;
  std::string compression;
  uint64_t compressed_size = 0, uncompressed_size = 0;
};
struct Attachment {
  uint64_t log_time = 0, create_time = 0;
  std::string name, media_type;
  std::string data;
  uint32_t crc = 0;
};
struct AttachmentIndex {
  uint64_t offset = 0, length = 0, log_time = 0, create_time = 0, data_size = 0;
  std::string name, media_type;
};
struct Statistics {
  uint64_t message_count = 0;
  uint16_t schema_count = 0;
  uint32_t channel_count = 0, attachment_count = 0, metadata_count = 0, chunk_count = 0;
  uint64_t message_start_time = 0, message_end_time = 0;
  std::map<uint16_t, uint64_t> channel_message_counts;
};
struct Metadata {
  std::string name;
  StringMap metadata;
};
struct MetadataIndex {
  uint64_t offset = 0, length = 0;
  std::string name;
};
struct SummaryOffset {
  uint8_t group_opcode = 0;
  uint64_t group_start = 0, group_length = 0;
};

// Reads little-endian fields from a record's content, checking every length
// against the content's end. `base` is the absolute offset of data[0], used
// only for messages.
class FieldReader {
 public:
  FieldReader(const uint8_t* data, size_t size, uint64_t base, const char* record)
      : data_(data), size_(size), base_(base), record_(record) {}
  uint8_t u8(const char* field);
  uint16_t u16(const char* field);
  uint32_t u32(const char* field);
  uint64_t u64(const char* field);
  std::string string(const char* field);
  // u32-prefixed byte string.
  std::string bytes32(const char* field);
  StringMap string_map(const char* field);
  // Returns [position, position + n) after checking n fits; advances.
  const uint8_t* take(uint64_t n, const char* field);
  size_t position() const { return at_; }
  size_t remaining() const { return size_ - at_; }
  [[noreturn]] void fail(const char* field, const std::string& what) const;

 private:
  const uint8_t* data_;
  size_t size_;
  uint64_t base_;
  const char* record_;
  size_t at_ = 0;
};

// Parsers for record content (without the opcode/length prefix); `offset` is
// the absolute file offset of the content, for error messages.
Header parse_header(const uint8_t* p, size_t n, uint64_t offset);
Footer parse_footer(const uint8_t* p, size_t n, uint64_t offset);
Schema parse_schema(const uint8_t* p, size_t n, uint64_t offset);
Channel parse_channel(const uint8_t* p, size_t n, uint64_t offset);
MessageHeader parse_message_header(const uint8_t* p, size_t n, uint64_t offset);
// Parses the fields before the records; does not check that records_size
// bytes follow (a chunk cut short by EOF is still partly readable).
ChunkHeader parse_chunk_header(const uint8_t* p, size_t n, uint64_t offset);
MessageIndex parse_message_index(const uint8_t* p, size_t n, uint64_t offset);
ChunkIndex parse_chunk_index(const uint8_t* p, size_t n, uint64_t offset);
Attachment parse_attachment(const uint8_t* p, size_t n, uint64_t offset);
AttachmentIndex parse_attachment_index(const uint8_t* p, size_t n, uint64_t offset);
Statistics parse_statistics(const uint8_t* p, size_t n, uint64_t offset);
Metadata parse_metadata(const uint8_t* p, size_t n, uint64_t offset);
MetadataIndex parse_metadata_index(const uint8_t* p, size_t n, uint64_t offset);
SummaryOffset parse_summary_offset(const uint8_t* p, size_t n, uint64_t offset);
uint32_t parse_data_end(const uint8_t* p, size_t n, uint64_t offset);

// Little-endian appenders used by the writer: each record is built as
// opcode + length placeholder + content, then the length is patched.
class RecordBuilder {
 public:
  explicit RecordBuilder(std::vector<uint8_t>* out) : out_(out) {}
  void begin(Op op);
  void end();  // patches the length of the record begun last
  void u8(uint8_t v) { out_->push_back(v); }
  void u16(uint16_t v) { raw(&v, 2); }
  void u32(uint32_t v) { raw(&v, 4); }
  void u64(uint64_t v) { raw(&v, 8); }
  void string(const std::string& s);
  void bytes32(const void* data, size_t n);
  void string_map(const StringMap& m);
  void raw(const void* data, size_t n);
  std::vector<uint8_t>& buffer() { return *out_; }

 private:
  std::vector<uint8_t>* out_;
  size_t record_start_ = 0;
};

// Whole records, appended to `out`.
void build_header(RecordBuilder& b, const Header& h);
void build_footer(RecordBuilder& b, const Footer& f);
void build_schema(RecordBuilder& b, const Schema& s);
void build_channel(RecordBuilder& b, const Channel& c);
void build_message(RecordBuilder& b, const MessageHeader& m, const void* data, size_t size);
void build_message_index(RecordBuilder& b, const MessageIndex& m);
void build_chunk_index(RecordBuilder& b, const ChunkIndex& c);
void build_attachment_index(RecordBuilder& b, const AttachmentIndex& a);
void build_statistics(RecordBuilder& b, const Statistics& s);
void build_metadata(RecordBuilder& b, const Metadata& m);
void build_metadata_index(RecordBuilder& b, const MetadataIndex& m);
void build_summary_offset(RecordBuilder& b, const SummaryOffset& s);
void build_data_end(RecordBuilder& b, uint32_t data_crc);
// Computes the attachment CRC over the preceding fields when `with_crc`.
void build_attachment(RecordBuilder& b, const Attachment& a, bool with_crc);

}  // namespace sensvla::io
