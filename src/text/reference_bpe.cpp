// Each step finds the adjacent pair with the lowest rank and merges every
// non-overlapping occurrence of it, left to right (the loop in GPT-2's
// encoder.py). With a trained merge list that equals merging one occurrence
// at a time, because a merge that uses a token always ranks after the merge
// that made it.
#include "text/reference_bpe.h"

#include "core/error.h"

namespace sensvla::text {

ReferenceBpe::ReferenceBpe(const TokenizerSpec& spec) {
  for (size_t rank = 0; rank < spec.merges.size(); ++rank) ranks_[spec.merges[rank]] = rank;
  for (const auto& [bytes, id] : spec.vocab) vocab_[bytes] = id;
}

std::vector<int32_t> ReferenceBpe::encode_word(std::string_view word) const {
  std::vector<std::string> parts;
  for (char c : word) parts.emplace_back(1, c);
  while (parts.size() > 1) {
    const std::pair<std::string, std::string>* best = nullptr;
    size_t best_rank = SIZE_MAX;
    for (size_t i = 0; i + 1 < parts.size(); ++i) {
      auto it = ranks_.find({parts[i], parts[i + 1]});
      if (it != ranks_.end() && it->second < best_rank) {
        best_rank = it->second;
        best = &it->first;
      }
    }
    if (best == nullptr) break;
    std::vector<std::string> merged;
    for (size_t i = 0; i < parts.size(); ++i) {
      if (i + 1 < parts.size() && parts[i] == best->first && parts[i + 1] == best->second) {
        merged.push_back(parts[i] + parts[i + 1]);
        ++i;
      } else {
        merged.push_back(parts[i]);
      }
    }
    parts = std::move(merged);
  }
  std::vector<int32_t> ids;
  for (const auto& part : parts) {
    auto it = vocab_.find(part);
    if (it == vocab_.end()) throw_internal("reference BPE produced a piece outside the vocab");
    ids.push_back(it->second);
  }
  return ids;
}

}  // namespace sensvla::text
