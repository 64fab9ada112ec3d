// PCRE2 specifics: the pattern is first aligned with the reference's Unicode
// tables (reference_unicode.h), UCP makes the classes that remain
// Unicode-aware, NO_UTF_CHECK skips a second validation of text the
// tokenizer has checked, and a match that exhausts the JIT stack (only
// possible on pathological inputs) is retried with the interpreter rather
// than failing.
#include "text/pretokenizer.h"

#include <pcre2.h>

#include <vector>

#include "core/error.h"
#include "text/reference_unicode.h"

namespace sensvla::text {
namespace {

std::string pcre2_message(int code) {
  PCRE2_UCHAR buf[256];
  pcre2_get_error_message(code, buf, sizeof buf);
  return reinterpret_cast<const char*>(buf);
}

// Owns one call's match data. JIT matches run on PCRE2's default 32 KiB
// machine stack; creating a private JIT stack per call would cost an mmap.
struct MatchScratch {
  explicit MatchScratch(const pcre2_code* code) : data(pcre2_match_data_create_from_pattern(code, nullptr)) {
    if (data == nullptr) throw_internal("out of memory for regex match data");
  }
  ~MatchScratch() { pcre2_match_data_free(data); }
  MatchScratch(const MatchScratch&) = delete;
  MatchScratch& operator=(const MatchScratch&) = delete;
  pcre2_match_data* data;
};

// Runs one match at `offset`; returns false when nothing matches any more.
bool next_match(const pcre2_code* code, bool jit, std::string_view text, size_t offset, MatchScratch* scratch,
                size_t* begin, size_t* end) {
  const auto* subject = reinterpret_cast<PCRE2_SPTR>(text.data());
  int rc =
      jit ? pcre2_jit_match(code, subject, text.size(), offset, 0, scratch->data, nullptr) : PCRE2_ERROR_JIT_STACKLIMIT;
  if (rc == PCRE2_ERROR_JIT_STACKLIMIT) {
    rc = pcre2_match(code, subject, text.size(), offset, PCRE2_NO_UTF_CHECK, scratch->data, nullptr);
  }
  if (rc == PCRE2_ERROR_NOMATCH) return false;
  if (rc < 0) throw_internal("pre-tokenizer regex failed at byte " + std::to_string(offset) + ": " + pcre2_message(rc));
  const PCRE2_SIZE* ovector = pcre2_get_ovector_pointer(scratch->data);
  *begin = ovector[0];
  *end = ovector[1];
  return true;
}

pcre2_code* compile(const std::string& pattern, int* error, PCRE2_SIZE* error_offset) {
  return pcre2_compile(reinterpret_cast<PCRE2_SPTR>(pattern.data()), pattern.size(), PCRE2_UTF | PCRE2_UCP, error,
                       error_offset, nullptr);
}

}  // namespace

RegexSplitter::RegexSplitter(const std::string& pattern) : pattern_(pattern) {
  int error = 0;
  PCRE2_SIZE error_offset = 0;
  // The pattern as written is compiled first, so that errors name its offsets.
  pcre2_code* verbatim = compile(pattern, &error, &error_offset);
  if (verbatim == nullptr) {
    throw_bad_input("pre-tokenizer regex does not compile at pattern offset " + std::to_string(error_offset) + ": " +
                    pcre2_message(error));
  }
  pcre2_code_free(verbatim);
  compiled_pattern_ = align_pattern_with_reference(pattern, true);
  for (bool newer : {true, false}) {
    const std::string aligned = newer ? compiled_pattern_ : align_pattern_with_reference(pattern, false);
    pcre2_code* code = compile(aligned, &error, &error_offset);
    if (code == nullptr) {
      pcre2_code_free(code_);
      throw_internal("aligned pre-tokenizer regex does not compile at offset " + std::to_string(error_offset) + ": " +
                     pcre2_message(error));
    }
    (newer ? code_ : plain_code_) = code;
  }
  // Without JIT support in the library the interpreter gives identical matches, only slower.
  jit_ = pcre2_jit_compile(code_, PCRE2_JIT_COMPLETE) == 0 && pcre2_jit_compile(plain_code_, PCRE2_JIT_COMPLETE) == 0;
}

RegexSplitter::~RegexSplitter() {
  pcre2_code_free(code_);
  pcre2_code_free(plain_code_);
}

void RegexSplitter::split(std::string_view text, const std::function<void(std::string_view)>& on_word) const {
  // Letters newer than PCRE2's tables are rare; the pattern that lists them
  // is only run on text that holds one.
  const pcre2_code* code = has_newer_letters(text) ? code_ : plain_code_;
  MatchScratch scratch(code);
  size_t at = 0;  // end of the last word handed out
  size_t search = 0;
  size_t begin = 0, end = 0;
  while (search <= text.size() && next_match(code, jit_, text, search, &scratch, &begin, &end)) {
    if (begin > at) on_word(text.substr(at, begin - at));  // a gap is a word of its own
    if (end > begin) {
      on_word(text.substr(begin, end - begin));
      at = search = end;
      continue;
    }
    // An empty match yields no word; step over one whole character.
    size_t step = 1;
    while (begin + step < text.size() && (static_cast<unsigned char>(text[begin + step]) & 0xC0) == 0x80) ++step;
    at = begin;
    search = begin + step;
  }
  if (at < text.size()) on_word(text.substr(at));
}

std::vector<std::string_view> RegexSplitter::split(std::string_view text) const {
  std::vector<std::string_view> words;
  split(text, [&](std::string_view w) { words.push_back(w); });
  return words;
}

}  // namespace sensvla::text
