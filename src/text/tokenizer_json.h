// Reading a Hugging Face tokenizer.json into a plain description of the
// tokenizer. Only the configuration the Qwen family uses is accepted:
// model BPE over the byte-level alphabet, an NFC (or no) normaliser, a Split
// pre-tokeniser (regex, Isolated) followed by ByteLevel without its own
// regex, ByteLevel (or no) decoder and post-processor, added tokens without
// strip/word options. Anything else is rejected with a message naming the
// key, because tokenising "almost" like the reference is worse than refusing.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "text/added_tokens.h"

namespace sensvla::text {

struct TokenizerSpec {
  std::string source;  // file name, for messages
  // Vocabulary in raw bytes (the byte-level spelling undone), with its ids.
  std::vector<std::pair<std::string, int32_t>> vocab;
  // Merges in rank order (rank = index), both sides in raw bytes.
  std::vector<std::pair<std::string, std::string>> merges;
  std::vector<AddedToken> added_tokens;
  std::string split_pattern;  // the pre-tokeniser regex, verbatim
  bool nfc = false;           // normaliser NFC (true) or none
};

// Throws BadInput naming `source` and the offending key.
TokenizerSpec parse_tokenizer_json(std::string_view json_text, const std::string& source);
TokenizerSpec load_tokenizer_spec(const std::string& path);

}  // namespace sensvla::text
