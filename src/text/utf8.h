// UTF-8 checks and conversions used at the tokenizer's boundaries: encode
// refuses ill-formed input (naming the byte offset), decode turns arbitrary
// token bytes back into well-formed text the way a lossy UTF-8 decoder does.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace sensvla::text {

inline constexpr size_t kValidUtf8 = static_cast<size_t>(-1);

// Byte offset of the first ill-formed sequence (overlong forms, surrogates,
// code points above U+10FFFF, truncated or stray continuation bytes), or
// kValidUtf8 when the whole string is well-formed.
size_t find_invalid_utf8(std::string_view s);

// Throws BadInput "invalid UTF-8 at byte offset N (byte 0xXX)" if s is ill-formed.
// `what` names the source in the message, e.g. "text" or "stdin line 3".
void require_valid_utf8(std::string_view s, const char* what);

// Appends the UTF-8 form of one Unicode scalar value.
void append_utf8(std::string* out, char32_t code_point);

// Well-formed copy of arbitrary bytes: every maximal ill-formed subpart
// becomes U+FFFD, as WHATWG's decoder (and so the JS reference) does it.
std::string to_valid_utf8(std::string_view bytes);

// Length of the well-formed sequence starting at s[at], or 0 if ill-formed.
size_t utf8_sequence_length(std::string_view s, size_t at);

}  // namespace sensvla::text
