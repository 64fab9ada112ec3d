// The GPT-2 byte-to-unicode alphabet. tokenizer.json spells every vocab entry
// and merge in this alphabet (byte 0x20 is "Ġ", 0x0A is "Ċ", ...) so that
// tokens are printable; the tokenizer itself works on raw bytes, so the
// mapping is only needed when loading the vocabulary and for display.
#pragma once

#include <array>
#include <string>
#include <string_view>

namespace sensvla::text {

// The code point that stands for each byte.
const std::array<char32_t, 256>& byte_to_unicode();

// Raw bytes of a token written in the byte-level alphabet; false (and *bytes
// unspecified) if it holds a character outside the alphabet or bad UTF-8.
bool byte_level_to_bytes(std::string_view token, std::string* bytes);

// The byte-level spelling of raw bytes (the inverse of byte_level_to_bytes).
std::string bytes_to_byte_level(std::string_view bytes);

}  // namespace sensvla::text
