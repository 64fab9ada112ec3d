// GPT-2's table: printable Latin-1 bytes (! .. ~, ¡ .. ¬, ® .. ÿ) stand for
// themselves; the remaining 68 bytes take U+0100, U+0101, ... in byte order.
#include "text/byte_level.h"

#include <unordered_map>

#include "text/utf8.h"

namespace sensvla::text {
namespace {

bool stands_for_itself(int b) {
  return (b >= 0x21 && b <= 0x7E) || (b >= 0xA1 && b <= 0xAC) || (b >= 0xAE && b <= 0xFF);
}

std::array<char32_t, 256> build_table() {
  std::array<char32_t, 256> table{};
  char32_t next = 0x100;
  for (int b = 0; b < 256; ++b) table[b] = stands_for_itself(b) ? static_cast<char32_t>(b) : next++;
  return table;
}

// Decodes one well-formed UTF-8 sequence at s[at]; returns its length (0: bad).
size_t decode_one(std::string_view s, size_t at, char32_t* cp) {
  size_t n = utf8_sequence_length(s, at);
  if (n == 0) return 0;
  const auto* p = reinterpret_cast<const unsigned char*>(s.data() + at);
  static constexpr unsigned char kLeadMask[5] = {0, 0x7F, 0x1F, 0x0F, 0x07};
  char32_t value = p[0] & kLeadMask[n];
  for (size_t i = 1; i < n; ++i) value = (value << 6) | (p[i] & 0x3F);
  *cp = value;
  return n;
}

}  // namespace

const std::array<char32_t, 256>& byte_to_unicode() {
  static const std::array<char32_t, 256> table = build_table();
  return table;
}

bool byte_level_to_bytes(std::string_view token, std::string* bytes) {
  static const std::unordered_map<char32_t, unsigned char> inverse = [] {
    std::unordered_map<char32_t, unsigned char> m;
    for (int b = 0; b < 256; ++b) m[byte_to_unicode()[b]] = static_cast<unsigned char>(b);
    return m;
  }();
  bytes->clear();
  for (size_t at = 0; at < token.size();) {
    char32_t cp;
    size_t n = decode_one(token, at, &cp);
    if (n == 0) return false;
    auto it = inverse.find(cp);
    if (it == inverse.end()) return false;
    bytes->push_back(static_cast<char>(it->second));
    at += n;
  }
  return true;
}

std::string bytes_to_byte_level(std::string_view bytes) {
  std::string out;
  for (unsigned char b : bytes) append_utf8(&out, byte_to_unicode()[b]);
  return out;
}

}  // namespace sensvla::text
