// The textbook GPT-2 BPE over strings, kept beside the fast BpeModel as an
// algorithmic reference (tests run both over the golden corpus and random
// words and require identical ids). Slow on purpose: std::map of string
// pairs, a fresh vector of strings per merge step.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "text/tokenizer_json.h"

namespace sensvla::text {

class ReferenceBpe {
 public:
  explicit ReferenceBpe(const TokenizerSpec& spec);
  // Ids of one word (raw bytes). Throws Internal if a result is not in the vocab.
  std::vector<int32_t> encode_word(std::string_view word) const;

 private:
  std::map<std::pair<std::string, std::string>, size_t> ranks_;
  std::map<std::string, int32_t> vocab_;
};

}  // namespace sensvla::text
