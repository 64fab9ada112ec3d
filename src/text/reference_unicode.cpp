// The pattern rewrite walks PCRE2 syntax just far enough to know whether an
// escape stands inside a character class: there \p{L} becomes more class
// items, outside it becomes a class of its own.
#include "text/reference_unicode.h"

#include <algorithm>
#include <cstdio>
#include <iterator>

#include "core/error.h"

namespace sensvla::text {
namespace {

#include "text/reference_unicode_tables.inc"

// Unicode White_Space (PropList.txt), what Oniguruma's \s matches.
constexpr CodePointRange kWhiteSpace[] = {{0x09, 0x0D}, {0x20, 0x20},     {0x85, 0x85},     {0xA0, 0xA0},
                                          {0x1680, 0x1680}, {0x2000, 0x200A}, {0x2028, 0x2029}, {0x202F, 0x202F},
                                          {0x205F, 0x205F}, {0x3000, 0x3000}};

template <size_t N>
std::string class_items(const CodePointRange (&ranges)[N]) {
  std::string items;
  char buf[32];
  for (const CodePointRange& r : ranges) {
    if (r.first == r.last) {
      std::snprintf(buf, sizeof buf, "\\x{%X}", static_cast<unsigned>(r.first));
    } else {
      std::snprintf(buf, sizeof buf, "\\x{%X}-\\x{%X}", static_cast<unsigned>(r.first), static_cast<unsigned>(r.last));
    }
    items += buf;
  }
  return items;
}

[[noreturn]] void unsupported(const std::string& pattern, size_t at, size_t length, const char* why) {
  throw_bad_input("pre-tokenizer regex: " + pattern.substr(at, length) + " at pattern offset " + std::to_string(at) +
                  " is not supported (" + why + ")");
}

const char* const kOnlyAligned = "only \\p{L}, \\p{N}, \\s and \\S are matched with the reference's Unicode tables";

// The class items of `\p{NAME}`, or "" for a property that is not aligned.
std::string property_items(const std::string& name, bool newer_letters) {
  if (name == "L") return "\\p{L}" + (newer_letters ? class_items(kLettersBeyondUnicode14) : "");
  if (name == "N") return "\\p{N}" + (newer_letters ? class_items(kNumbersBeyondUnicode14) : "");
  return "";
}

template <size_t N>
bool in_ranges(char32_t cp, const CodePointRange (&ranges)[N]) {
  const auto* it = std::upper_bound(std::begin(ranges), std::end(ranges), cp,
                                    [](char32_t v, const CodePointRange& r) { return v < r.first; });
  return it != std::begin(ranges) && cp <= (it - 1)->last;
}

}  // namespace

std::string align_pattern_with_reference(const std::string& pattern, bool newer_letters) {
  const std::string space = class_items(kWhiteSpace);
  std::string out;
  bool in_class = false;
  for (size_t i = 0; i < pattern.size(); ++i) {
    const char c = pattern[i];
    if (c == '[' && !in_class) {
      in_class = true;
      out += c;
      if (i + 1 < pattern.size() && pattern[i + 1] == '^') out += pattern[++i];
      if (i + 1 < pattern.size() && pattern[i + 1] == ']') out += pattern[++i];  // a leading ']' is literal
      continue;
    }
    if (c == '[' && in_class && i + 1 < pattern.size() && (pattern[i + 1] == ':' || pattern[i + 1] == '=')) {
      unsupported(pattern, i, std::min<size_t>(pattern.find(']', i) - i + 1, 12), kOnlyAligned);
    }
    if (c == ']' && in_class) in_class = false;
    if (c != '\\' || i + 1 >= pattern.size()) {
      out += c;
      continue;
    }
    const size_t at = i;
    const char e = pattern[++i];
    if (e == 'p' || e == 'P') {
      std::string name;
      if (i + 1 < pattern.size() && pattern[i + 1] == '{') {
        size_t close = pattern.find('}', i);
        if (close == std::string::npos) unsupported(pattern, at, 3, "unclosed property");
        name = pattern.substr(i + 2, close - i - 2);
        i = close;
      } else if (i + 1 < pattern.size()) {
        name = pattern.substr(++i, 1);
      }
      const std::string items = property_items(name, newer_letters);
      if (items.empty() || (e == 'P' && in_class)) unsupported(pattern, at, i - at + 1, kOnlyAligned);
      out += in_class ? items : (e == 'P' ? "[^" : "[") + items + "]";
    } else if (e == 's') {
      out += in_class ? space : "[" + space + "]";
    } else if (e == 'S') {
      if (in_class) unsupported(pattern, at, 2, "\\S inside a class");
      out += "[^" + space + "]";
    } else if (std::string("dDwWhHvVRXNbBQ").find(e) != std::string::npos) {
      unsupported(pattern, at, 2, kOnlyAligned);
    } else {
      out += c;  // any other escape stands for itself
      out += e;
    }
  }
  return out;
}

bool has_newer_letters(std::string_view text) {
  static_assert(kLettersBeyondUnicode14[0].first >= 0x1000 && kNumbersBeyondUnicode14[0].first >= 0x1000,
                "the scan below skips characters before U+1000 unseen");
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  for (size_t at = 0; at < text.size();) {
    if (s[at] < 0xE1) {  // ASCII or up to U+0FFF: one step per byte is enough
      ++at;
      continue;
    }
    char32_t cp;
    if (s[at] < 0xF0) {
      cp = (char32_t{s[at]} & 0x0F) << 12 | (char32_t{s[at + 1]} & 0x3F) << 6 | (s[at + 2] & 0x3F);
      at += 3;
    } else {
      cp = (char32_t{s[at]} & 0x07) << 18 | (char32_t{s[at + 1]} & 0x3F) << 12 | (char32_t{s[at + 2]} & 0x3F) << 6 |
           (s[at + 3] & 0x3F);
      at += 4;
    }
    if (in_ranges(cp, kLettersBeyondUnicode14) || in_ranges(cp, kNumbersBeyondUnicode14)) return true;
  }
  return false;
}

bool unknown_to_reference_nfc(char32_t cp) {
  return cp >= kUnknownToReferenceNfc[0].first && in_ranges(cp, kUnknownToReferenceNfc);
}

}  // namespace sensvla::text
