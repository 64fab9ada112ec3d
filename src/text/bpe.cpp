// Merge ranks are indices into the merges list; a later duplicate of a pair
// overrides the earlier one, which is what both Hugging Face `tokenizers` and
// the JS reference do when they build their rank maps.
#include "text/bpe.h"

#include <cstring>
#include <queue>

#include "core/error.h"
#include "text/byte_level.h"

namespace sensvla::text {
namespace {

constexpr int32_t kNoRank = INT32_MAX;

std::string shown(const std::string& bytes) { return "'" + bytes_to_byte_level(bytes) + "'"; }

}  // namespace

BpeModel::BpeModel(const TokenizerSpec& spec) {
  int32_t max_id = -1;
  ids_.reserve(spec.vocab.size());
  for (const auto& [bytes, id] : spec.vocab) {
    ids_.emplace(bytes, id);
    max_id = std::max(max_id, id);
  }
  id_bytes_.assign(static_cast<size_t>(max_id + 1), std::string());
  for (const auto& [bytes, id] : spec.vocab) id_bytes_[static_cast<size_t>(id)] = bytes;

  for (int b = 0; b < 256; ++b) {
    int32_t id = token_id(std::string(1, static_cast<char>(b)));
    if (id < 0) {
      throw_bad_input(spec.source + ": vocab has no token for byte 0x" + "0123456789ABCDEF"[b >> 4] +
                      "0123456789ABCDEF"[b & 15] + " (expected all 256 byte-level tokens)");
    }
    byte_ids_[static_cast<size_t>(b)] = id;
  }

  size_t capacity = 1;
  while (capacity < 2 * spec.merges.size() + 2) capacity *= 2;
  table_.assign(capacity, Merge{});
  shift_ = 64 - __builtin_ctzll(capacity);
  for (size_t rank = 0; rank < spec.merges.size(); ++rank) {
    const auto& [left, right] = spec.merges[rank];
    int32_t l = token_id(left), r = token_id(right), m = token_id(left + right);
    if (l < 0 || r < 0 || m < 0) {
      const std::string& missing = l < 0 ? left : r < 0 ? right : left + right;
      throw_bad_input(spec.source + ": model.merges[" + std::to_string(rank) + "] (" + shown(left) + " " +
                      shown(right) + ") needs " + shown(missing) + ", which is not in model.vocab");
    }
    insert_merge(l, r, static_cast<int32_t>(rank), m);
  }
}

int32_t BpeModel::token_id(std::string_view bytes) const {
  auto it = ids_.find(std::string(bytes));
  return it == ids_.end() ? -1 : it->second;
}

void BpeModel::insert_merge(int32_t left, int32_t right, int32_t rank, int32_t merged) {
  uint64_t key = pair_key(left, right);
  size_t mask = table_.size() - 1;
  for (size_t slot = slot_of(key);; slot = (slot + 1) & mask) {
    Merge& m = table_[slot];
    if (m.key == kEmpty || m.key == key) {
      m = Merge{key, rank, merged};
      return;
    }
  }
}

const BpeModel::Merge* BpeModel::find_merge(int32_t left, int32_t right) const {
  uint64_t key = pair_key(left, right);
  size_t mask = table_.size() - 1;
  for (size_t slot = slot_of(key);; slot = (slot + 1) & mask) {
    const Merge& m = table_[slot];
    if (m.key == key) return &m;
    if (m.key == kEmpty) return nullptr;
  }
}

void BpeModel::encode_word(std::string_view word, std::vector<int32_t>* out) const {
  if (word.size() <= kScanMaxBytes) {
    encode_word_scan(word, out);
  } else {
    encode_word_heap(word, out);
  }
}

void BpeModel::encode_word_scan(std::string_view word, std::vector<int32_t>* out) const {
  if (word.size() > kScanMaxBytes) throw_internal("encode_word_scan: word longer than kScanMaxBytes");
  int32_t sym[kScanMaxBytes], rank[kScanMaxBytes], merged[kScanMaxBytes];
  size_t n = word.size();
  for (size_t i = 0; i < n; ++i) sym[i] = byte_ids_[static_cast<unsigned char>(word[i])];
  // rank[i], merged[i] describe the pair (sym[i], sym[i + 1]).
  auto look_up = [&](size_t i) {
    const Merge* m = find_merge(sym[i], sym[i + 1]);
    rank[i] = m ? m->rank : kNoRank;
    merged[i] = m ? m->merged : -1;
  };
  for (size_t i = 0; i + 1 < n; ++i) look_up(i);
  while (n > 1) {
    size_t best = 0;
    for (size_t i = 1; i + 1 < n; ++i) {
      if (rank[i] < rank[best]) best = i;  // strict: leftmost wins ties
    }
    if (rank[best] == kNoRank) break;
    sym[best] = merged[best];
    size_t tail = n - best - 2;  // symbols after the absorbed right one
    std::memmove(sym + best + 1, sym + best + 2, tail * sizeof(int32_t));
    if (tail > 0) {
      std::memmove(rank + best + 1, rank + best + 2, (tail - 1) * sizeof(int32_t));
      std::memmove(merged + best + 1, merged + best + 2, (tail - 1) * sizeof(int32_t));
    }
    --n;
    if (best > 0) look_up(best - 1);
    if (best + 1 < n) look_up(best);
  }
  out->insert(out->end(), sym, sym + n);
}

void BpeModel::encode_word_heap(std::string_view word, std::vector<int32_t>* out) const {
  const auto n = static_cast<int32_t>(word.size());
  if (n == 0) return;
  // A doubly linked list over byte positions; a merged symbol lives at the
  // position of its left part, so the position orders ties leftmost-first.
  std::vector<int32_t> sym(n), prev(n), next(n);
  for (int32_t i = 0; i < n; ++i) {
    sym[i] = byte_ids_[static_cast<unsigned char>(word[i])];
    prev[i] = i - 1;
    next[i] = i + 1 < n ? i + 1 : -1;
  }
  struct Candidate {
    int32_t rank, pos, left, right;  // the pair (left, right) seen at pos
    bool operator>(const Candidate& o) const { return rank != o.rank ? rank > o.rank : pos > o.pos; }
  };
  std::priority_queue<Candidate, std::vector<Candidate>, std::greater<Candidate>> heap;
  auto offer = [&](int32_t pos) {
    if (pos < 0 || next[pos] < 0) return;
    if (const Merge* m = find_merge(sym[pos], sym[next[pos]])) heap.push({m->rank, pos, sym[pos], sym[next[pos]]});
  };
  for (int32_t i = 0; i + 1 < n; ++i) offer(i);
  while (!heap.empty()) {
    Candidate c = heap.top();
    heap.pop();
    int32_t right = next[c.pos];
    // Stale if either side has merged since: their symbols no longer match.
    if (sym[c.pos] != c.left || right < 0 || sym[right] != c.right) continue;
    sym[c.pos] = find_merge(c.left, c.right)->merged;
    sym[right] = -1;
    next[c.pos] = next[right];
    if (next[right] >= 0) prev[next[right]] = c.pos;
    offer(prev[c.pos]);
    offer(c.pos);
  }
  for (int32_t i = 0; i >= 0; i = next[i]) out->push_back(sym[i]);
}

}  // namespace sensvla::text
