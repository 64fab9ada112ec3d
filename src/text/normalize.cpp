// utf8proc does the Unicode work (decomposition, canonical ordering,
// composition); this file only decides which stretches need it.
#include "text/normalize.h"

#include <utf8proc.h>

#include <cstdlib>

#include "core/error.h"

namespace sensvla::text {
namespace {

bool is_ascii(char c) { return static_cast<unsigned char>(c) < 0x80; }

void nfc_chunk(std::string_view chunk, std::string* out) {
  utf8proc_uint8_t* result = nullptr;
  utf8proc_ssize_t n = utf8proc_map(reinterpret_cast<const utf8proc_uint8_t*>(chunk.data()),
                                    static_cast<utf8proc_ssize_t>(chunk.size()), &result,
                                    static_cast<utf8proc_option_t>(UTF8PROC_STABLE | UTF8PROC_COMPOSE));
  if (n < 0) {
    // Callers validate UTF-8 first, so this is a broken invariant, not bad data.
    throw_internal(std::string("utf8proc NFC failed: ") + utf8proc_errmsg(n));
  }
  out->append(reinterpret_cast<const char*>(result), static_cast<size_t>(n));
  std::free(result);
}

}  // namespace

void nfc_append(std::string_view text, std::string* out) {
  size_t at = 0;
  while (at < text.size()) {
    size_t run = at;
    while (run < text.size() && is_ascii(text[run])) ++run;
    if (run == text.size()) {
      out->append(text.substr(at));
      return;
    }
    // text[run] starts a non-ASCII stretch; the ASCII byte before it joins it.
    size_t chunk_begin = run > at ? run - 1 : run;
    out->append(text.substr(at, chunk_begin - at));
    size_t chunk_end = run;
    while (chunk_end < text.size() && !is_ascii(text[chunk_end])) ++chunk_end;
    nfc_chunk(text.substr(chunk_begin, chunk_end - chunk_begin), out);
    at = chunk_end;
  }
}

std::string nfc(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  nfc_append(text, &out);
  return out;
}

}  // namespace sensvla::text
