// Well-formedness follows Unicode table 3-7: the second byte's range depends
// on the lead byte, which is what rules out overlong forms, surrogates and
// values beyond U+10FFFF without decoding the code point.
#include "text/utf8.h"

#include <cstdint>
#include <cstdio>

#include "core/error.h"

namespace sensvla::text {
namespace {

// Number of well-formed bytes of the (possibly truncated) sequence at s[at]:
// equals the full length when complete, otherwise the maximal subpart seen.
struct SequenceScan {
  size_t valid;   // bytes that belong to a well-formed prefix
  size_t needed;  // full length the lead byte announces (0: not a lead byte)
};

SequenceScan scan_sequence(std::string_view s, size_t at) {
  const auto b0 = static_cast<unsigned char>(s[at]);
  if (b0 < 0x80) return {1, 1};
  unsigned char lo = 0x80, hi = 0xBF;
  size_t needed;
  if (b0 >= 0xC2 && b0 <= 0xDF) {
    needed = 2;
  } else if (b0 >= 0xE0 && b0 <= 0xEF) {
    needed = 3;
    if (b0 == 0xE0) lo = 0xA0;  // overlong
    if (b0 == 0xED) hi = 0x9F;  // surrogates
  } else if (b0 >= 0xF0 && b0 <= 0xF4) {
    needed = 4;
    if (b0 == 0xF0) lo = 0x90;  // overlong
    if (b0 == 0xF4) hi = 0x8F;  // beyond U+10FFFF
  } else {
    return {0, 0};
  }
  size_t valid = 1;
  for (; valid < needed && at + valid < s.size(); ++valid) {
    const auto b = static_cast<unsigned char>(s[at + valid]);
    if (b < lo || b > hi) break;
    lo = 0x80;
    hi = 0xBF;
  }
  return {valid, needed};
}

}  // namespace

size_t utf8_sequence_length(std::string_view s, size_t at) {
  SequenceScan scan = scan_sequence(s, at);
  return scan.needed != 0 && scan.valid == scan.needed ? scan.valid : 0;
}

size_t find_invalid_utf8(std::string_view s) {
  size_t at = 0;
  while (at < s.size()) {
    // ASCII fast path, eight bytes at a time.
    while (at + 8 <= s.size()) {
      uint64_t word;
      __builtin_memcpy(&word, s.data() + at, 8);
      if (word & 0x8080808080808080ull) break;
      at += 8;
    }
    if (at >= s.size()) break;
    size_t n = utf8_sequence_length(s, at);
    if (n == 0) return at;
    at += n;
  }
  return kValidUtf8;
}

void require_valid_utf8(std::string_view s, const char* what) {
  size_t bad = find_invalid_utf8(s);
  if (bad == kValidUtf8) return;
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s: invalid UTF-8 at byte offset %zu (byte 0x%02X)", what, bad,
                static_cast<unsigned>(static_cast<unsigned char>(s[bad])));
  throw_bad_input(buf);
}

void append_utf8(std::string* out, char32_t cp) {
  if (cp < 0x80) {
    out->push_back(static_cast<char>(cp));
  } else if (cp < 0x800) {
    out->push_back(static_cast<char>(0xC0 | (cp >> 6)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else if (cp < 0x10000) {
    out->push_back(static_cast<char>(0xE0 | (cp >> 12)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  } else {
    out->push_back(static_cast<char>(0xF0 | (cp >> 18)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
  }
}

std::string to_valid_utf8(std::string_view bytes) {
  std::string out;
  out.reserve(bytes.size());
  size_t at = 0;
  while (at < bytes.size()) {
    SequenceScan scan = scan_sequence(bytes, at);
    if (scan.needed != 0 && scan.valid == scan.needed) {
      out.append(bytes.substr(at, scan.valid));
      at += scan.valid;
    } else {
      // A maximal subpart (at least one byte) collapses into one U+FFFD.
      out.append("\xEF\xBF\xBD");
      at += scan.valid == 0 ? 1 : scan.valid;
    }
  }
  return out;
}

}  // namespace sensvla::text
