// A byte trie over the added tokens' contents. Text between matches is plain
// text; a table of first bytes lets the scan skip most positions with one test.
#include "text/added_tokens.h"

#include <algorithm>
#include <cstring>

namespace sensvla::text {

AddedTokenMatcher::AddedTokenMatcher(const std::vector<AddedToken>& tokens) : nodes_(1) {
  for (size_t t = 0; t < tokens.size(); ++t) {
    const std::string& content = tokens[t].content;
    if (content.empty()) continue;  // an empty token would match everywhere
    first_bytes_.set(static_cast<unsigned char>(content[0]));
    int32_t node = 0;
    for (char c : content) {
      auto byte = static_cast<unsigned char>(c);
      int32_t next = child(node, byte);
      if (next < 0) {
        next = static_cast<int32_t>(nodes_.size());
        nodes_.emplace_back();
        auto& kids = nodes_[node].children;
        kids.insert(std::lower_bound(kids.begin(), kids.end(), std::make_pair(byte, int32_t{0})), {byte, next});
      }
      node = next;
    }
    if (nodes_[node].token < 0) nodes_[node].token = static_cast<int32_t>(t);  // first listed wins on duplicates
  }
}

int32_t AddedTokenMatcher::child(int32_t node, unsigned char byte) const {
  const auto& kids = nodes_[node].children;
  auto it = std::lower_bound(kids.begin(), kids.end(), std::make_pair(byte, int32_t{0}));
  return it != kids.end() && it->first == byte ? it->second : -1;
}

size_t AddedTokenMatcher::longest_at(std::string_view text, size_t at, int32_t* token) const {
  size_t best = 0;
  int32_t node = 0;
  for (size_t i = at; i < text.size(); ++i) {
    node = child(node, static_cast<unsigned char>(text[i]));
    if (node < 0) break;
    if (nodes_[node].token >= 0) {
      best = i + 1 - at;
      *token = nodes_[node].token;
    }
  }
  return best;
}

AddedTokenMatcher::Match AddedTokenMatcher::find(std::string_view text, size_t from) const {
  if (nodes_.size() == 1) return {};
  // Qwen's added tokens all start with '<': then memchr skips ahead fastest.
  const bool one_first_byte = first_bytes_.count() == 1;
  const auto only = static_cast<char>(nodes_[0].children.front().first);
  for (size_t at = from; at < text.size(); ++at) {
    if (one_first_byte) {
      const void* hit = std::memchr(text.data() + at, only, text.size() - at);
      if (hit == nullptr) return {};
      at = static_cast<size_t>(static_cast<const char*>(hit) - text.data());
    } else if (!first_bytes_.test(static_cast<unsigned char>(text[at]))) {
      continue;
    }
    int32_t token = -1;
    size_t length = longest_at(text, at, &token);
    if (length > 0) return {at, length, token};
  }
  return {};
}

}  // namespace sensvla::text
