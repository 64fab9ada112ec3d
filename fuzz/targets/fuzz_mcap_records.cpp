// libFuzzer target: the MCAP reader on arbitrary bytes. Opening may reject
// the input with sensvla::Error (not MCAP, no header); anything it accepts
// must read to the end, summary-indexed and by linear scan, without crashing,
// hanging or reading outside the input. Every message handed out must lie
// inside the input or a decompressed chunk, which ASan checks as we touch it.
// The input is also fed to each record parser directly, selected by byte 0.
#include <cstddef>
#include <cstdint>

#include "core/error.h"
#include "io/mcap_reader.h"
#include "io/mcap_records.h"

using namespace sensvla::io;

namespace {

void read_everything(const uint8_t* data, size_t size, bool scan) {
  ReaderOptions options;
  options.force_linear_scan = scan;
  McapReader reader(view_source(data, size), options);
  uint64_t sum = 0;
  reader.read_messages({}, [&](const MessageView& m) {
    for (size_t i = 0; i < m.size; ++i) sum += m.data[i];
    if (m.channel == nullptr) __builtin_trap();
  });
  ReadOptions filtered;
  filtered.topics = {"/a"};
  filtered.start_time = 10;
  filtered.end_time = 1000;
  reader.read_messages(filtered, [&](const MessageView& m) {
    if (m.log_time < 10 || m.log_time > 1000 || m.channel->topic != "/a") __builtin_trap();
  });
  reader.metadata();
  reader.attachments();
  (void)sum;
}

void parse_record(const uint8_t* data, size_t size) {
  if (size == 0) return;
  const uint8_t* p = data + 1;
  const size_t n = size - 1;
  switch (data[0] % 16) {
    case 1: parse_header(p, n, 0); break;
    case 2: parse_footer(p, n, 0); break;
    case 3: parse_schema(p, n, 0); break;
    case 4: parse_channel(p, n, 0); break;
    case 5: parse_message_header(p, n, 0); break;
    case 6: parse_chunk_header(p, n, 0); break;
    case 7: parse_message_index(p, n, 0); break;
    case 8: parse_chunk_index(p, n, 0); break;
    case 9: parse_attachment(p, n, 0); break;
    case 10: parse_attachment_index(p, n, 0); break;
    case 11: parse_statistics(p, n, 0); break;
    case 12: parse_metadata(p, n, 0); break;
    case 13: parse_metadata_index(p, n, 0); break;
    case 14: parse_summary_offset(p, n, 0); break;
    case 15: parse_data_end(p, n, 0); break;
    default: break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  for (bool scan : {false, true}) {
    try {
      read_everything(data, size, scan);
    } catch (const sensvla::Error&) {
    }
  }
  try {
    parse_record(data, size);
  } catch (const sensvla::Error&) {
  }
  return 0;
}
