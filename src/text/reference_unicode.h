// Where the Unicode data of our libraries differs from that of Hugging Face
// `tokenizers`, the Rust library the Qwen3 models were trained with, and what
// the tokenizer does about it. The Rust library's regex engine (Oniguruma)
// knows Unicode 16.0, PCRE2 10.42 knows 14.0; its NFC (the crate
// unicode-normalization-alignments) knows only Unicode 9.0, utf8proc 2.8
// knows 15.0. Ids follow the Rust library:
//
//  - the pre-tokeniser pattern is rewritten before PCRE2 compiles it:
//    \p{L} and \p{N} gain the letters and numbers of Unicode 15.0-16.0, and
//    \s / \S become Unicode White_Space written out (PCRE2's \s also takes
//    U+180E MONGOLIAN VOWEL SEPARATOR, a format character since Unicode 6.3;
//    Oniguruma's does not). Other classes (\d, \w, \h, \b, other properties,
//    POSIX classes) would use PCRE2's tables unchecked, so they are refused;
//  - NFC treats the characters whose normalisation data is newer than
//    Unicode 9.0 (about 220, marks of recent scripts mostly) as inert
//    starters: not reordered, not composed, not decomposed.
//
// The tables (reference_unicode_tables.inc) are measured on the Rust library
// by scripts/reference/tokenizer_unicode_tables.py, and the parity test
// checks every code point against it (tests/text/test_tokenizer_hf_parity.cpp).
#pragma once

#include <string>
#include <string_view>

namespace sensvla::text {

struct CodePointRange {
  char32_t first, last;
};

// The pattern PCRE2 compiles for `pattern` (tokenizer.json's Split regex):
// the same, with \s and \S spelled as the reference matches them, and
// \p{L} and \p{N} too when `newer_letters` (the extra ranges make PCRE2 about
// 3x slower, so text without such characters runs the pattern without them).
// Throws BadInput naming the offset of a class it cannot align.
std::string align_pattern_with_reference(const std::string& pattern, bool newer_letters = true);

// Whether well-formed UTF-8 `text` holds a letter or number that the
// reference knows and PCRE2's tables do not (Unicode 15.0-16.0).
bool has_newer_letters(std::string_view text);

// True for characters the reference's NFC does not know but utf8proc may
// normalise: NFC must leave them, and what follows them, alone.
bool unknown_to_reference_nfc(char32_t cp);

}  // namespace sensvla::text
