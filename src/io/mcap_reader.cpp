// MCAP reader: opening (magic, header, footer, summary or scan) and indexed
// message reads. See mcap_reader.h for the recovery rules.
#include "io/mcap_reader.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <deque>
#include <future>

#include "core/error.h"
#include "io/chunk_cache.h"
#include "io/compression.h"
#include "io/crc32.h"

namespace sensvla::io {
namespace {

uint64_t load_u64(const uint8_t* p) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}

std::string hex32(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%08x", v);
  return buf;
}

}  // namespace

struct McapReader::Unit {
  uint64_t start_time = 0, end_time = 0;
  uint64_t file_offset = 0;
  int64_t chunk = -1;  // index into chunks_, or -1 for a top-level message at file_offset
};

struct McapReader::Entry {
  uint64_t log_time;
  const uint8_t* record;  // Message record content
  uint64_t length;
  uint64_t end_offset;
};

McapReader::McapReader(std::shared_ptr<ByteSource> source, ReaderOptions options)
    : source_(std::move(source)), options_(std::move(options)) {
  data_ = source_->data();
  size_ = source_->size();
  const std::string& name = source_->name();
  if (size_ < sizeof(kMcapMagic) || std::memcmp(data_, kMcapMagic, sizeof(kMcapMagic)) != 0) {
    throw_bad_input(name + ": not an MCAP file: expected magic 89 4D 43 41 50 30 0D 0A at offset 0");
  }
  const uint64_t at = sizeof(kMcapMagic);
  if (size_ < at + kRecordPrefix) {
    throw_bad_input(name + ": file ends at offset " + std::to_string(size_) + ", inside the Header record at offset 8");
  }
  if (data_[at] != static_cast<uint8_t>(Op::Header)) {
    throw_bad_input(name + ": expected a Header record (opcode 0x01) at offset 8, found opcode " +
                    std::to_string(data_[at]));
  }
  uint64_t length = load_u64(data_ + at + 1);
  if (length > size_ - at - kRecordPrefix) {
    throw_bad_input(name + ": Header record at offset 8 claims " + std::to_string(length) + " bytes, only " +
                    std::to_string(size_ - at - kRecordPrefix) + " remain");
  }
  header_ = parse_header(data_ + at + kRecordPrefix, length, at + kRecordPrefix);
  data_start_ = at + kRecordPrefix + length;
  data_end_ = size_;

  if (!options_.force_linear_scan) has_summary_ = read_summary();
  indexed_ = has_summary_ && (!chunks_.empty() || (statistics_ && statistics_->message_count == 0));
  if (!indexed_) {
    // The scan rebuilds what the summary would have said; drop the summary's
    // offsets so nothing is listed twice.
    chunks_.clear();
    metadata_offsets_.clear();
    attachment_offsets_.clear();
    scan_data_section();
  }
  chunk_partial_.resize(chunks_.size(), 0);
}

std::unique_ptr<McapReader> McapReader::open(const std::string& path, ReaderOptions options) {
  return std::make_unique<McapReader>(open_file_source(path), std::move(options));
}

void McapReader::report(uint64_t offset, const std::string& message) {
  Problem p{offset, source_->name() + ": offset " + std::to_string(offset) + ": " + message};
  problems_.push_back(p);
  if (options_.on_problem) options_.on_problem(p);
}

void McapReader::add_schema(Schema s) {
  if (s.id == 0) return;  // id 0 is reserved for "no schema"
  schemas_.emplace(s.id, std::move(s));
}

void McapReader::add_channel(Channel c) { channels_.emplace(c.id, std::move(c)); }

bool McapReader::read_summary() {
  if (size_ < data_start_ + kFooterRecord + sizeof(kMcapMagic)) return false;  // the scan reports it
  if (std::memcmp(data_ + size_ - sizeof(kMcapMagic), kMcapMagic, sizeof(kMcapMagic)) != 0) {
    report(size_, "file does not end with the MCAP magic (cut short or still being written); scanning records");
    return false;
  }
  const uint64_t footer_at = size_ - sizeof(kMcapMagic) - kFooterRecord;
  if (data_[footer_at] != static_cast<uint8_t>(Op::Footer) || load_u64(data_ + footer_at + 1) != kFooterContent) {
    report(footer_at, "no Footer record before the trailing magic; scanning records");
    return false;
  }
  Footer footer = parse_footer(data_ + footer_at + kRecordPrefix, kFooterContent, footer_at + kRecordPrefix);
  data_end_ = footer_at;
  if (footer.summary_start == 0) return false;  // a valid file without summary
  if (footer.summary_start < data_start_ || footer.summary_start > footer_at) {
    report(footer_at, "Footer summary_start " + std::to_string(footer.summary_start) + " lies outside [" +
                          std::to_string(data_start_) + ", " + std::to_string(footer_at) + "]; scanning records");
    return false;
  }
  if (options_.verify_crcs && footer.summary_crc != 0) {
    uint32_t crc = crc32(data_ + footer.summary_start, footer_at + kRecordPrefix + 16 - footer.summary_start);
    if (crc != footer.summary_crc) {
      report(footer.summary_start, "summary CRC mismatch (stored " + hex32(footer.summary_crc) + ", computed " +
                                       hex32(crc) + "); scanning records");
      return false;
    }
  }
  try {
    uint64_t at = footer.summary_start;
    while (at < footer_at) {
      if (footer_at - at < kRecordPrefix) throw_bad_input("summary record prefix at offset " + std::to_string(at) + " runs into the Footer");
      uint8_t op = data_[at];
      uint64_t length = load_u64(data_ + at + 1);
      const uint64_t content = at + kRecordPrefix;
      if (length > footer_at - content) {
        throw_bad_input(std::string(op_name(op)) + " record at offset " + std::to_string(at) + " claims " +
                        std::to_string(length) + " bytes, the summary has " + std::to_string(footer_at - content));
      }
      const uint8_t* p = data_ + content;
      switch (static_cast<Op>(op)) {
        case Op::Schema: add_schema(parse_schema(p, length, content)); break;
        case Op::Channel: add_channel(parse_channel(p, length, content)); break;
        case Op::Statistics: statistics_ = parse_statistics(p, length, content); break;
        case Op::ChunkIndex: {
          ChunkIndex ci = parse_chunk_index(p, length, content);
          if (ci.chunk_start_offset < data_start_ || ci.chunk_length > footer.summary_start ||
              ci.chunk_start_offset > footer.summary_start - ci.chunk_length) {
            throw_bad_input("ChunkIndex at offset " + std::to_string(at) + " points at [" +
                            std::to_string(ci.chunk_start_offset) + ", +" + std::to_string(ci.chunk_length) +
                            ") outside the data section");
          }
          chunks_.push_back(std::move(ci));
          break;
        }
        case Op::MetadataIndex: metadata_offsets_.push_back(parse_metadata_index(p, length, content).offset); break;
        case Op::AttachmentIndex:
          attachment_offsets_.push_back(parse_attachment_index(p, length, content).offset);
          break;
        default: break;  // summary offsets, and records of later format versions
      }
      at = content + length;
    }
  } catch (const Error& e) {
    report(footer.summary_start, std::string("damaged summary: ") + e.what() + "; scanning records");
    schemas_.clear();
    channels_.clear();
    statistics_.reset();
    chunks_.clear();
    metadata_offsets_.clear();
    attachment_offsets_.clear();
    return false;
  }
  data_end_ = footer.summary_start;
  return true;
}

void McapReader::scan_data_section() {
  uint64_t at = data_start_;
  bool ended = false;         // saw DataEnd/Footer, or reached a valid footer
  bool truncated = false;
  int64_t indexes_for = -1;  // chunk whose MessageIndex records may follow
  while (at < data_end_) {
    if (data_end_ - at < kRecordPrefix) {
      report(at, "file ends inside a record prefix (" + std::to_string(data_end_ - at) + " bytes left)");
      truncated = true;
      break;
    }
    const uint8_t op = data_[at];
    const uint64_t length = load_u64(data_ + at + 1);
    const uint64_t content = at + kRecordPrefix;
    if (length > data_end_ - content) {
      if (op == static_cast<uint8_t>(Op::Chunk)) scan_chunk_tail(at, data_ + content, data_end_ - content);
      report(at, std::string(op_name(op)) + " record claims " + std::to_string(length) + " bytes, only " +
                     std::to_string(data_end_ - content) + " remain: file truncated or record damaged");
      truncated = true;
      break;
    }
    const uint8_t* p = data_ + content;
    if (op != static_cast<uint8_t>(Op::MessageIndex)) indexes_for = -1;
    try {
      switch (static_cast<Op>(op)) {
        case Op::Schema: add_schema(parse_schema(p, length, content)); break;
        case Op::Channel: add_channel(parse_channel(p, length, content)); break;
        case Op::Message:
          parse_message_header(p, length, content);
          loose_messages_.push_back(at);
          break;
        case Op::Chunk: {
          ChunkHeader h = parse_chunk_header(p, length, content);
          if (h.records_size > content + length - h.records_offset) {
            throw_bad_input("Chunk records of " + std::to_string(h.records_size) + " bytes overrun the record");
          }
          ChunkIndex ci;
          ci.message_start_time = h.message_start_time;
          ci.message_end_time = h.message_end_time;
          ci.chunk_start_offset = at;
          ci.chunk_length = kRecordPrefix + length;
          ci.compression = h.compression;
          ci.compressed_size = h.records_size;
          ci.uncompressed_size = h.uncompressed_size;
          chunks_.push_back(std::move(ci));
          indexes_for = static_cast<int64_t>(chunks_.size()) - 1;
          break;
        }
        case Op::MessageIndex:
          if (indexes_for >= 0) {
            MessageIndex mi = parse_message_index(p, length, content);
            chunks_[indexes_for].message_index_offsets[mi.channel_id] = at;
            chunks_[indexes_for].message_index_length += kRecordPrefix + length;
          }
          break;
        case Op::Metadata: metadata_offsets_.push_back(at); break;
        case Op::Attachment: attachment_offsets_.push_back(at); break;
        case Op::DataEnd: {
          uint32_t stored = parse_data_end(p, length, content);
          if (options_.verify_crcs && stored != 0 && crc32(data_, at) != stored) {
            report(at, "data section CRC mismatch (stored " + hex32(stored) + ", computed " + hex32(crc32(data_, at)) + ")");
          }
          ended = true;
          break;
        }
        case Op::Footer: ended = true; break;
        default: break;  // summary records and unknown opcodes are skipped by length
      }
    } catch (const Error& e) {
      report(at, e.what());
    }
    at = content + length;
    if (op == static_cast<uint8_t>(Op::Footer)) break;
  }
  if (!ended && !truncated && data_end_ == size_) {
    report(at, "no DataEnd or Footer record: the recording was not closed");
  }
}

void McapReader::scan_chunk_tail(uint64_t offset, const uint8_t* content, size_t available) {
  // Only stored chunks are readable in part: their records are plain bytes.
  try {
    ChunkHeader h = parse_chunk_header(content, available, offset + kRecordPrefix);
    if (!h.compression.empty()) return;
    ChunkIndex ci;
    ci.message_start_time = h.message_start_time;
    ci.message_end_time = h.message_end_time;
    ci.chunk_start_offset = offset;
    ci.chunk_length = kRecordPrefix + available;
    ci.compressed_size = ci.uncompressed_size =
        std::min<uint64_t>(h.records_size, offset + kRecordPrefix + available - h.records_offset);
    chunks_.push_back(std::move(ci));
    chunk_partial_.resize(chunks_.size(), 0);
    chunk_partial_.back() = 1;
  } catch (const Error&) {
    // The chunk header itself is cut: nothing to recover.
  }
}

McapReader::LoadedChunk McapReader::load_chunk(size_t index, ByteBuffer* buffer) const {
  LoadedChunk out;
  auto fail = [&out](std::string why) {
    out.problem = std::move(why);
    return out;
  };
  const ChunkIndex& ci = chunks_[index];
  const uint64_t at = ci.chunk_start_offset;
  const bool partial = chunk_partial_[index] != 0;
  if (at > size_ || size_ - at < kRecordPrefix || data_[at] != static_cast<uint8_t>(Op::Chunk)) {
    return fail("chunk index points at a record that is not a Chunk");
  }
  const uint64_t length = load_u64(data_ + at + 1);
  if (!partial && length <= size_ - at - kRecordPrefix) source_->prefetch(at, kRecordPrefix + length);
  if (!partial && (length != ci.chunk_length - kRecordPrefix || length > size_ - at - kRecordPrefix)) {
    return fail("Chunk record length " + std::to_string(length) + " disagrees with its index (" +
                   std::to_string(ci.chunk_length - kRecordPrefix) + ") or the file size");
  }
  const uint64_t content = at + kRecordPrefix;
  const uint64_t available = partial ? ci.chunk_length - kRecordPrefix : length;
  ChunkHeader h;
  try {
    h = parse_chunk_header(data_ + content, available, content);
  } catch (const Error& e) {
    return fail(e.what());
  }
  if (partial) {
    out.ok = true;
    out.records = data_ + h.records_offset;
    out.size = ci.uncompressed_size;
    return out;
  }
  if (h.records_size > content + length - h.records_offset || h.compression != ci.compression ||
      h.uncompressed_size != ci.uncompressed_size) {
    return fail("Chunk header (compression '" + h.compression + "', " + std::to_string(h.records_size) + " -> " +
                   std::to_string(h.uncompressed_size) + " bytes) disagrees with its chunk index or record length");
  }
  const uint8_t* stored = data_ + h.records_offset;
  if (h.compression.empty()) {
    if (h.records_size != h.uncompressed_size) {
      return fail("stored Chunk holds " + std::to_string(h.records_size) + " bytes, uncompressed_size says " +
                     std::to_string(h.uncompressed_size));
    }
    if (options_.verify_crcs && h.uncompressed_crc != 0) {
      const uint32_t crc = crc32(stored, h.records_size);
      if (crc != h.uncompressed_crc) {
        return fail("Chunk CRC mismatch (stored " + hex32(h.uncompressed_crc) + ", computed " + hex32(crc) +
                       "); its messages are skipped");
      }
    }
    out.records = stored;
    out.size = h.records_size;
    out.ok = true;
    return out;
  }
  ChunkCache* cache = options_.chunk_cache.get();
  if (cache) {
    // The key names the file and its size: a reader of another file under
    // the same name (rewritten since) cannot be handed these records.
    if (auto hit = cache->find(source_->name(), size_, at)) {
      out.records = hit->data();
      out.size = hit->size();
      out.held = std::move(hit);
      out.ok = true;
      return out;
    }
    // Its own mapping: a long-lived cached chunk must not take heap space
    // that short-lived buffers (batch tensors) would otherwise reuse warm.
    auto fresh = std::make_shared<ByteBuffer>(ByteBuffer::Storage::Mapping);
    if (!decompress_checked(h, fresh.get(), &out.problem)) return out;
    out.records = fresh->data();
    out.size = fresh->size();
    out.held = fresh;
    cache->insert(source_->name(), size_, at, std::move(fresh));
    out.ok = true;
    return out;
  }
  if (!decompress_checked(h, buffer, &out.problem)) return out;
  out.records = buffer->data();
  out.size = buffer->size();
  out.ok = true;
  return out;
}

bool McapReader::decompress_checked(const ChunkHeader& h, ByteBuffer* into, std::string* problem) const {
  std::string error;
  if (!decompress(h.compression, data_ + h.records_offset, h.records_size, h.uncompressed_size, into, &error)) {
    *problem = "Chunk cannot be decompressed: " + error + "; its messages are skipped";
    return false;
  }
  if (options_.verify_crcs && h.uncompressed_crc != 0) {
    const uint32_t crc = crc32(into->data(), into->size());
    if (crc != h.uncompressed_crc) {
      *problem = "Chunk CRC mismatch (stored " + hex32(h.uncompressed_crc) + ", computed " + hex32(crc) +
                 "); its messages are skipped";
      return false;
    }
  }
  return true;
}

bool McapReader::wanted_channel(uint16_t id, const ReadOptions& options, std::vector<char>* wanted) {
  char& w = (*wanted)[id];
  if (w >= 0) return w != 0;
  auto it = channels_.find(id);
  if (it == channels_.end()) return true;  // unknown yet: decided when the channel appears
  w = options.topics.empty() ||
      std::find(options.topics.begin(), options.topics.end(), it->second.topic) != options.topics.end();
  return w != 0;
}

void McapReader::collect_chunk(size_t index, const uint8_t* records, size_t size, const ReadOptions& options,
                               const std::vector<char>& wanted, bool use_indexes, std::vector<Entry>* out) {
  const ChunkIndex& ci = chunks_[index];
  const uint64_t end_offset = ci.chunk_start_offset + ci.chunk_length;
  // Records of a stored chunk end where they end in the file; compressed ones
  // only become readable with their whole chunk.
  const uint64_t stored_base = ci.compression.empty() ? static_cast<uint64_t>(records - data_) : 0;
  auto push = [&](uint64_t record_at, uint64_t length, uint64_t log_time) {
    uint64_t end = ci.compression.empty() ? stored_base + record_at + kRecordPrefix + length : end_offset;
    out->push_back({log_time, records + record_at + kRecordPrefix, length, end});
  };
  auto in_range = [&](uint64_t t) { return t >= options.start_time && t <= options.end_time; };

  if (use_indexes) {
    const size_t first = out->size();
    try {
      for (const auto& [channel_id, index_at] : ci.message_index_offsets) {
        if (!wanted[channel_id]) continue;
        if (index_at > size_ || size_ - index_at < kRecordPrefix ||
            data_[index_at] != static_cast<uint8_t>(Op::MessageIndex) ||
            load_u64(data_ + index_at + 1) > size_ - index_at - kRecordPrefix) {
          throw_bad_input("no MessageIndex record at offset " + std::to_string(index_at));
        }
        MessageIndex mi = parse_message_index(data_ + index_at + kRecordPrefix, load_u64(data_ + index_at + 1),
                                              index_at + kRecordPrefix);
        for (const auto& [t, off] : mi.records) {
          if (!in_range(t)) continue;
          if (off > size || size - off < kRecordPrefix + kMessageHeaderSize || records[off] != static_cast<uint8_t>(Op::Message)) {
            throw_bad_input("MessageIndex entry offset " + std::to_string(off) + " is not a Message in the chunk");
          }
          uint64_t length = load_u64(records + off + 1);
          if (length > size - off - kRecordPrefix || length < kMessageHeaderSize) {
            throw_bad_input("Message at chunk offset " + std::to_string(off) + " overruns the chunk");
          }
          push(off, length, t);
        }
      }
      return;
    } catch (const Error& e) {
      report(ci.chunk_start_offset, std::string("message index unusable (") + e.what() + "); scanning the chunk");
      out->resize(first);
    }
  }
  uint64_t at = 0;
  while (at < size) {
    if (size - at < kRecordPrefix || load_u64(records + at + 1) > size - at - kRecordPrefix) {
      // A chunk cut by EOF was reported when the file was scanned.
      if (!chunk_partial_[index]) {
        report(ci.chunk_start_offset, "record at uncompressed offset " + std::to_string(at) + " overruns the chunk");
      }
      break;
    }
    const uint8_t op = records[at];
    const uint64_t length = load_u64(records + at + 1);
    const uint8_t* p = records + at + kRecordPrefix;
    try {
      if (op == static_cast<uint8_t>(Op::Message)) {
        MessageHeader m = parse_message_header(p, length, ci.chunk_start_offset);
        if (in_range(m.log_time) && (wanted[m.channel_id] != 0)) push(at, length, m.log_time);
      } else if (op == static_cast<uint8_t>(Op::Schema)) {
        add_schema(parse_schema(p, length, ci.chunk_start_offset));
      } else if (op == static_cast<uint8_t>(Op::Channel)) {
        add_channel(parse_channel(p, length, ci.chunk_start_offset));
      }
    } catch (const Error& e) {
      report(ci.chunk_start_offset, e.what());
    }
    at += kRecordPrefix + length;
  }
}

size_t McapReader::read_messages(const ReadOptions& options, const std::function<void(const MessageView&)>& fn) {
  std::vector<char> wanted(65536, -1);
  for (const auto& [id, c] : channels_) wanted_channel(id, options, &wanted);
  auto overlaps = [&](uint64_t a, uint64_t b) { return b >= options.start_time && a <= options.end_time; };

  std::vector<Unit> units;
  for (size_t i = 0; i < chunks_.size(); ++i) {
    const ChunkIndex& ci = chunks_[i];
    if (!overlaps(ci.message_start_time, ci.message_end_time)) continue;
    if (!options.topics.empty() && !ci.message_index_offsets.empty()) {
      bool any = false;
      for (const auto& kv : ci.message_index_offsets) any = any || wanted_channel(kv.first, options, &wanted);
      if (!any) continue;
    }
    units.push_back({ci.message_start_time, ci.message_end_time, ci.chunk_start_offset, static_cast<int64_t>(i)});
  }
  for (uint64_t at : loose_messages_) {
    MessageHeader m = parse_message_header(data_ + at + kRecordPrefix, load_u64(data_ + at + 1), at + kRecordPrefix);
    if (overlaps(m.log_time, m.log_time) && wanted_channel(m.channel_id, options, &wanted)) {
      units.push_back({m.log_time, m.log_time, at, -1});
    }
  }
  const bool by_time = options.order == ReadOptions::Order::LogTime;
  std::sort(units.begin(), units.end(), [by_time](const Unit& a, const Unit& b) {
    if (by_time && a.start_time != b.start_time) return a.start_time < b.start_time;
    return a.file_offset < b.file_offset;
  });

  // A group is a run of units whose time ranges overlap; only within a
  // group must messages be merged to come out in log-time order.
  std::vector<std::pair<size_t, size_t>> groups;
  for (size_t i = 0; i < units.size();) {
    size_t j = i + 1;
    uint64_t group_end = units[i].end_time;
    // Strictly less: chunks that only touch (a tick split across the chunk
    // boundary) stay apart and keep file order for the shared timestamp.
    while (by_time && j < units.size() && units[j].start_time < group_end) {
      group_end = std::max(group_end, units[j].end_time);
      ++j;
    }
    groups.emplace_back(i, j);
    i = j;
  }
  // Loads every chunk of group g into buffer set `set`.
  auto prepare = [this, &units, &groups](size_t g, size_t set) {
    const auto [i, j] = groups[g];
    std::vector<LoadedChunk> loads(j - i);
    for (size_t k = i; k < j; ++k) {
      if (units[k].chunk >= 0) loads[k - i] = load_chunk(static_cast<size_t>(units[k].chunk), &buffer_sets_[set][k - i]);
    }
    return loads;
  };
  auto group_bytes = [&](size_t g) {
    uint64_t n = 0;
    for (size_t k = groups[g].first; k < groups[g].second; ++k) {
      if (units[k].chunk >= 0) n += chunks_[units[k].chunk].uncompressed_size;
    }
    return n;
  };
  // Group g uses set g % sets: with `depth` groups in flight and one being
  // consumed, a set is reused only after its group's callbacks have run.
  const size_t depth = options.prefetch ? static_cast<size_t>(std::max(1, options.prefetch_depth)) : 1;
  const size_t sets = depth + 1;
  if (buffer_sets_.size() < sets) buffer_sets_.resize(sets);
  auto launch = [&](size_t g) {
    const size_t set = g % sets;
    const size_t n = groups[g].second - groups[g].first;
    if (buffer_sets_[set].size() < n) buffer_sets_[set].resize(n);
    const bool async = options.prefetch && group_bytes(g) >= (1u << 20);
    return std::async(async ? std::launch::async : std::launch::deferred, prepare, g, set);
  };

  std::vector<Entry> entries;
  std::vector<char> reported_channel(65536, 0);
  size_t count = 0;
  // Futures of groups g .. g + depth - 1; destroying one waits for its
  // thread, so an exception from the callback cannot leave a load running.
  std::deque<std::future<std::vector<LoadedChunk>>> in_flight;
  for (size_t g = 0; g < std::min(depth, groups.size()); ++g) in_flight.push_back(launch(g));
  for (size_t g = 0; g < groups.size(); ++g) {
    std::vector<LoadedChunk> loads = in_flight.front().get();
    in_flight.pop_front();
    if (g + depth < groups.size()) in_flight.push_back(launch(g + depth));  // overlaps with the callbacks below
    const auto [i, j] = groups[g];
    entries.clear();
    for (size_t k = i; k < j; ++k) {
      const Unit& u = units[k];
      if (u.chunk < 0) {
        uint64_t length = load_u64(data_ + u.file_offset + 1);
        entries.push_back({u.start_time, data_ + u.file_offset + kRecordPrefix, length,
                           u.file_offset + kRecordPrefix + length});
        continue;
      }
      const LoadedChunk& lc = loads[k - i];
      if (!lc.ok) {
        report(chunks_[u.chunk].chunk_start_offset, lc.problem);
        continue;
      }
      const bool use_indexes = !options.topics.empty() && !chunks_[u.chunk].message_index_offsets.empty();
      collect_chunk(static_cast<size_t>(u.chunk), lc.records, lc.size, options, wanted, use_indexes, &entries);
    }
    if (by_time) {
      auto earlier = [](const Entry& a, const Entry& b) { return a.log_time < b.log_time; };
      if (!std::is_sorted(entries.begin(), entries.end(), earlier)) {
        std::stable_sort(entries.begin(), entries.end(), earlier);
      }
    }
    for (const Entry& e : entries) {
      MessageHeader m = parse_message_header(e.record, e.length, 0);
      auto it = channels_.find(m.channel_id);
      if (it == channels_.end()) {
        if (!reported_channel[m.channel_id]) {
          reported_channel[m.channel_id] = 1;
          report(e.end_offset, "message for unknown channel id " + std::to_string(m.channel_id) + " skipped");
        }
        continue;
      }
      if (!wanted_channel(m.channel_id, options, &wanted)) continue;
      MessageView view;
      view.channel = &it->second;
      auto s = schemas_.find(it->second.schema_id);
      view.schema = s == schemas_.end() ? nullptr : &s->second;
      view.sequence = m.sequence;
      view.log_time = m.log_time;
      view.publish_time = m.publish_time;
      view.data = e.record + kMessageHeaderSize;
      view.size = e.length - kMessageHeaderSize;
      view.end_offset = e.end_offset;
      fn(view);
      ++count;
    }
  }
  return count;
}

std::vector<Metadata> McapReader::metadata() {
  std::vector<Metadata> out;
  for (uint64_t at : metadata_offsets_) {
    try {
      if (at > size_ || size_ - at < kRecordPrefix || data_[at] != static_cast<uint8_t>(Op::Metadata) ||
          load_u64(data_ + at + 1) > size_ - at - kRecordPrefix) {
        throw_bad_input("no Metadata record at offset " + std::to_string(at));
      }
      out.push_back(parse_metadata(data_ + at + kRecordPrefix, load_u64(data_ + at + 1), at + kRecordPrefix));
    } catch (const Error& e) {
      report(at, e.what());
    }
  }
  return out;
}

std::vector<Attachment> McapReader::attachments() {
  std::vector<Attachment> out;
  for (uint64_t at : attachment_offsets_) {
    try {
      if (at > size_ || size_ - at < kRecordPrefix || data_[at] != static_cast<uint8_t>(Op::Attachment) ||
          load_u64(data_ + at + 1) > size_ - at - kRecordPrefix) {
        throw_bad_input("no Attachment record at offset " + std::to_string(at));
      }
      Attachment a = parse_attachment(data_ + at + kRecordPrefix, load_u64(data_ + at + 1), at + kRecordPrefix);
      out.push_back(std::move(a));
    } catch (const Error& e) {
      report(at, e.what());
    }
  }
  return out;
}

}  // namespace sensvla::io
