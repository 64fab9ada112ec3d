// NFC normalisation (the Qwen3 tokenizer's only normaliser), via utf8proc.
#pragma once

#include <string>
#include <string_view>

namespace sensvla::text {

// NFC of well-formed UTF-8. ASCII stretches are copied untouched and only the
// non-ASCII runs (with the ASCII character before each, which a combining
// mark may compose with) go through utf8proc: a boundary just before an ASCII
// character is always safe because no ASCII character composes with what
// precedes it.
void nfc_append(std::string_view text, std::string* out);
std::string nfc(std::string_view text);

}  // namespace sensvla::text
