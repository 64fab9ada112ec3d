// utf8proc does the Unicode work (decomposition, canonical ordering,
// composition); this file only decides which stretches need it. Every
// composition pair in Unicode has a mark (general category M) or a Hangul
// V/T jamo as its second character, which is what makes the test in
// kind_of() sufficient; test_utf8.cpp checks it over every code point.
// Characters the reference's NFC does not know (reference_unicode.h) are
// barriers: copied as they are, and never handed to utf8proc.
#include "text/normalize.h"

#include <utf8proc.h>

#include <cstdlib>

#include "core/error.h"
#include "text/reference_unicode.h"

namespace sensvla::text {
namespace {

void nfc_chunk(std::string_view chunk, std::string* out) {
  utf8proc_uint8_t* result = nullptr;
  utf8proc_ssize_t n =
      utf8proc_map(reinterpret_cast<const utf8proc_uint8_t*>(chunk.data()), static_cast<utf8proc_ssize_t>(chunk.size()),
                   &result, static_cast<utf8proc_option_t>(UTF8PROC_STABLE | UTF8PROC_COMPOSE));
  if (n < 0) {
    // Callers validate UTF-8 first, so this is a broken invariant, not bad data.
    throw_internal(std::string("utf8proc NFC failed: ") + utf8proc_errmsg(n));
  }
  out->append(reinterpret_cast<const char*>(result), static_cast<size_t>(n));
  std::free(result);
}

enum class Kind {
  kInert,    // NFC leaves it alone, though it may compose with what follows
  kActive,   // NFC may change it or join it to the character before
  kBarrier,  // NFC must leave it alone and not join anything to it
};

bool utf8proc_active(utf8proc_int32_t cp) {
  if ((cp >= 0x1161 && cp <= 0x1175) || (cp >= 0x11A8 && cp <= 0x11C2)) return true;  // Hangul V, T
  const utf8proc_property_t* p = utf8proc_get_property(cp);
  if (p->combining_class != 0) return true;
  if (p->category == UTF8PROC_CATEGORY_MN || p->category == UTF8PROC_CATEGORY_MC ||
      p->category == UTF8PROC_CATEGORY_ME) {
    return true;
  }
  return p->decomp_type == 0 && p->decomp_seqindex != UINT16_MAX;  // canonical decomposition
}

// A barrier that utf8proc would leave alone on its own counts as inert here;
// nfc_append() checks the character before a run for being a barrier.
Kind kind_of(utf8proc_int32_t cp) {
  if (cp < 0x80 || !utf8proc_active(cp)) return Kind::kInert;
  return unknown_to_reference_nfc(static_cast<char32_t>(cp)) ? Kind::kBarrier : Kind::kActive;
}

// Decodes the well-formed character at text[at]; returns its byte length.
size_t next_char(std::string_view text, size_t at, utf8proc_int32_t* cp) {
  utf8proc_ssize_t n = utf8proc_iterate(reinterpret_cast<const utf8proc_uint8_t*>(text.data() + at),
                                        static_cast<utf8proc_ssize_t>(text.size() - at), cp);
  if (n <= 0) throw_internal("nfc: ill-formed UTF-8 reached the normaliser");
  return static_cast<size_t>(n);
}

}  // namespace

void nfc_append(std::string_view text, std::string* out) {
  size_t copied = 0;             // text[0, copied) is already in *out
  size_t prev = 0;               // start of the character before `at`
  utf8proc_int32_t prev_cp = 0;  // that character
  size_t at = 0;
  while (at < text.size()) {
    if (static_cast<unsigned char>(text[at]) < 0x80) {
      prev_cp = static_cast<unsigned char>(text[at]);
      prev = at++;
      continue;
    }
    utf8proc_int32_t cp;
    size_t n = next_char(text, at, &cp);
    if (kind_of(cp) != Kind::kActive) {
      prev = at;
      prev_cp = cp;
      at += n;
      continue;
    }
    // An active run: from the character before it (unless a barrier) to the next inactive one.
    const bool join_prev = at > 0 && !unknown_to_reference_nfc(static_cast<char32_t>(prev_cp));
    size_t begin = join_prev ? prev : at;
    size_t end = at + n;
    while (end < text.size()) {
      size_t m = next_char(text, end, &cp);
      if (kind_of(cp) != Kind::kActive) break;
      end += m;
    }
    out->append(text.substr(copied, begin - copied));
    nfc_chunk(text.substr(begin, end - begin), out);
    copied = end;
    prev = at = end;  // text[end] is inactive: it starts the next stretch
    prev_cp = 0;      // not read: the next character is inactive and becomes prev itself
  }
  out->append(text.substr(copied));
}

bool nfc_may_change(std::string_view text) {
  for (size_t at = 0; at < text.size();) {
    if (static_cast<unsigned char>(text[at]) < 0x80) {
      ++at;
      continue;
    }
    utf8proc_int32_t cp;
    at += next_char(text, at, &cp);
    if (kind_of(cp) == Kind::kActive) return true;
  }
  return false;
}

std::string nfc(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  nfc_append(text, &out);
  return out;
}

std::string nfc_reference(std::string_view text) {
  std::string out;
  size_t piece = 0;  // start of the text since the last barrier
  for (size_t at = 0; at < text.size();) {
    utf8proc_int32_t cp;
    size_t n = next_char(text, at, &cp);
    if (unknown_to_reference_nfc(static_cast<char32_t>(cp))) {
      if (at > piece) nfc_chunk(text.substr(piece, at - piece), &out);
      out.append(text.substr(at, n));
      piece = at + n;
    }
    at += n;
  }
  if (text.size() > piece) nfc_chunk(text.substr(piece), &out);
  return out;
}

}  // namespace sensvla::text
