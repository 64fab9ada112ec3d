// Byte-level BPE by merge rank, the fast path. A word's bytes start as the
// 256 single-byte tokens and the adjacent pair with the lowest merge rank is
// merged (leftmost first on ties) until no pair has a merge. Pairs are looked
// up as (left id, right id) in an open-addressing table that also stores the
// merged id, so no strings are built while merging.
//
// Two merge loops give the same result: for short words a scan over a small
// array (cache-friendly, most words are < 16 bytes), for long words a binary
// heap over a linked list (O(n log n), so a 1 MB run of one character stays
// linear-ish). reference_bpe.h holds the plain string version they are
// tested against.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "text/tokenizer_json.h"

namespace sensvla::text {

class BpeModel {
 public:
  // Throws BadInput if a merge names a token missing from the vocabulary or a
  // byte has no single-byte token.
  explicit BpeModel(const TokenizerSpec& spec);

  // Appends the ids of one pre-tokenised word (raw bytes, non-empty).
  void encode_word(std::string_view word, std::vector<int32_t>* out) const;
  // The two merge loops, public so tests can check them against each other.
  void encode_word_scan(std::string_view word, std::vector<int32_t>* out) const;
  void encode_word_heap(std::string_view word, std::vector<int32_t>* out) const;

  // Words up to this many bytes take the scan loop.
  static constexpr size_t kScanMaxBytes = 64;

  // Raw bytes of a vocabulary id ("" for ids that only added tokens use).
  const std::string& token_bytes(int32_t id) const { return id_bytes_[static_cast<size_t>(id)]; }
  // The id of a vocabulary entry given in raw bytes, or -1.
  int32_t token_id(std::string_view bytes) const;
  // One more than the largest vocabulary id.
  size_t id_limit() const { return id_bytes_.size(); }

 private:
  struct Merge {
    uint64_t key = kEmpty;  // left id << 32 | right id
    int32_t rank = 0;
    int32_t merged = -1;
  };
  static constexpr uint64_t kEmpty = ~uint64_t{0};
  static uint64_t pair_key(int32_t left, int32_t right) {
    return (static_cast<uint64_t>(static_cast<uint32_t>(left)) << 32) | static_cast<uint32_t>(right);
  }
  size_t slot_of(uint64_t key) const { return static_cast<size_t>((key * 0x9E3779B97F4A7C15ull) >> shift_); }
  const Merge* find_merge(int32_t left, int32_t right) const;
  void insert_merge(int32_t left, int32_t right, int32_t rank, int32_t merged);

  std::vector<Merge> table_;  // power-of-two size, at most half full
  int shift_ = 64;
  std::array<int32_t, 256> byte_ids_{};
  std::vector<std::string> id_bytes_;
  std::unordered_map<std::string, int32_t> ids_;
};

}  // namespace sensvla::text
