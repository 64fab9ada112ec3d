// NFC normalisation (the Qwen3 tokenizer's only normaliser), via utf8proc.
#pragma once

#include <string>
#include <string_view>

namespace sensvla::text {

// NFC of well-formed UTF-8 as Hugging Face tokenizers computes it: utf8proc's
// NFC, except that characters whose normalisation data is newer than the
// reference's (Unicode 9.0; reference_unicode.h) are inert starters that
// nothing composes or reorders across. Most text is already NFC, so only the
// stretches that NFC can change go through utf8proc: each maximal run of
// "active" characters (marks, characters with a canonical decomposition,
// Hangul vowel and trailing jamo) together with the one character before it,
// which they may compose with. Everything else is copied. A cut just before
// an inactive character is safe because it has combining class 0, never
// decomposes and is never the second half of a composition.
void nfc_append(std::string_view text, std::string* out);
std::string nfc(std::string_view text);

// False when NFC certainly leaves `text` unchanged (no active character).
bool nfc_may_change(std::string_view text);

// The same through utf8proc on all the text between those newer characters,
// the reference the fast path is tested against.
std::string nfc_reference(std::string_view text);

}  // namespace sensvla::text
