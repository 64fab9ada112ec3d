// Added (special) tokens are cut out of the raw text before normalisation and
// pre-tokenisation, so that "<|im_start|>" is one id and never BPE pieces.
// Matching is leftmost-longest over bytes, as in Hugging Face `tokenizers`
// (and the JS reference's trie): at the first position where any added token
// starts, the longest one that matches there wins.
#pragma once

#include <bitset>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace sensvla::text {

struct AddedToken {
  int32_t id = -1;
  std::string content;
  bool special = false;  // skipped by decode(..., skip_special = true)
};

class AddedTokenMatcher {
 public:
  explicit AddedTokenMatcher(const std::vector<AddedToken>& tokens);

  struct Match {
    size_t begin = 0;    // byte offset in the text
    size_t length = 0;   // 0: no match
    int32_t token = -1;  // index into the token list given to the constructor
  };
  // The leftmost-longest match at or after `from`.
  Match find(std::string_view text, size_t from) const;

 private:
  struct Node {
    std::vector<std::pair<unsigned char, int32_t>> children;  // sorted by byte
    int32_t token = -1;                                       // token ending here
  };
  int32_t child(int32_t node, unsigned char byte) const;
  size_t longest_at(std::string_view text, size_t at, int32_t* token) const;

  std::vector<Node> nodes_;       // nodes_[0] is the root
  std::bitset<256> first_bytes_;  // bytes some token starts with, to skip fast
};

}  // namespace sensvla::text
