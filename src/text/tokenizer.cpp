// The word -> ids cache is what makes encoding fast on real text (a few
// thousand distinct words cover most of it). It lives in a thread_local slot
// tagged with the tokenizer's instance number, so encode() stays const and
// lock-free; a thread that switches tokenizers just starts a fresh cache.
#include "text/tokenizer.h"

#include <algorithm>
#include <atomic>
#include <cstring>

#include "core/error.h"
#include "text/normalize.h"
#include "text/utf8.h"

namespace sensvla::text {
namespace {

// Bounded cache of BPE results: words up to kMaxWordBytes, cleared when it
// holds kMaxEntries (clearing is cheaper than LRU bookkeeping and the
// working set of natural text refills it quickly). Open addressing over flat
// arrays: std::unordered_map<std::string, ...> cost a third of encode time
// in node-chasing and hashing.
class WordCache {
 public:
  static constexpr size_t kMaxWordBytes = 256;
  static constexpr size_t kMaxEntries = size_t{1} << 17;

  WordCache() : slots_(2 * kMaxEntries) {}

  // Appends the cached ids of `word` to *ids; false if absent.
  bool append(std::string_view word, std::vector<int32_t>* ids) const {
    const uint64_t h = hash(word);
    const uint64_t prefix = head(word);
    for (size_t i = h & mask(); slots_[i].key_len != 0; i = (i + 1) & mask()) {
      const Slot& s = slots_[i];
      if (s.hash != h || s.prefix != prefix || s.key_len != word.size()) continue;
      if (word.size() > 8 && std::memcmp(keys_.data() + s.key_at, word.data() + 8, word.size() - 8) != 0) continue;
      if (s.ids_len == 1) {
        ids->push_back(s.first_id);
      } else {
        ids->insert(ids->end(), ids_.begin() + s.ids_at, ids_.begin() + s.ids_at + s.ids_len);
      }
      return true;
    }
    return false;
  }
  void store(std::string_view word, const int32_t* ids, size_t n) {
    if (word.empty() || word.size() > kMaxWordBytes || n == 0) return;
    if (entries_ >= kMaxEntries) reset();
    const uint64_t h = hash(word);
    size_t i = h & mask();
    while (slots_[i].key_len != 0) i = (i + 1) & mask();
    Slot& s = slots_[i];
    s = Slot{h,
             head(word),
             static_cast<uint32_t>(keys_.size()),
             static_cast<uint32_t>(ids_.size()),
             ids[0],
             static_cast<uint16_t>(word.size()),
             static_cast<uint16_t>(n)};
    if (word.size() > 8) keys_.append(word.substr(8));
    if (n > 1) ids_.insert(ids_.end(), ids, ids + n);
    ++entries_;
  }
  void reset() {
    std::fill(slots_.begin(), slots_.end(), Slot{});
    keys_.clear();
    ids_.clear();
    entries_ = 0;
  }

 private:
  // 32 bytes. Words of up to 8 bytes that are one token (most of them) are
  // answered from the slot alone; longer keys and id lists live in arenas.
  struct Slot {
    uint64_t hash = 0;
    uint64_t prefix = 0;              // first 8 bytes of the word, zero padded
    uint32_t key_at = 0, ids_at = 0;  // offsets into keys_ (bytes after 8) and ids_
    int32_t first_id = 0;
    uint16_t key_len = 0, ids_len = 0;  // key_len 0: empty slot
  };
  size_t mask() const { return slots_.size() - 1; }
  static uint64_t head(std::string_view w) {
    uint64_t v = 0;
    std::memcpy(&v, w.data(), std::min<size_t>(8, w.size()));
    return v;
  }
  // 8 bytes per multiply-xorshift step; words are short, so this beats a
  // general-purpose hash and mixes well enough for linear probing.
  static uint64_t hash(std::string_view w) {
    uint64_t h = 0x9E3779B97F4A7C15ull ^ w.size();
    size_t at = 0;
    for (; at + 8 <= w.size(); at += 8) {
      uint64_t chunk;
      std::memcpy(&chunk, w.data() + at, 8);
      h = (h ^ chunk) * 0xBF58476D1CE4E5B9ull;
      h ^= h >> 29;
    }
    uint64_t tail = 0;
    std::memcpy(&tail, w.data() + at, w.size() - at);
    h = (h ^ tail) * 0x94D049BB133111EBull;
    return h ^ (h >> 31);
  }

  std::vector<Slot> slots_;  // power of two, at most half full
  std::string keys_;
  std::vector<int32_t> ids_;
  size_t entries_ = 0;
};

WordCache& cache_for(uint64_t instance) {
  struct Slot {
    uint64_t owner = 0;
    WordCache cache;
  };
  thread_local Slot slot;
  if (slot.owner != instance) {
    slot.cache.reset();
    slot.owner = instance;
  }
  return slot.cache;
}

std::atomic<uint64_t> next_instance{1};

}  // namespace

Tokenizer::Tokenizer(const TokenizerSpec& spec)
    : bpe_(spec),
      splitter_(spec.split_pattern),
      nfc_(spec.nfc),
      added_(spec.added_tokens),
      matcher_(spec.added_tokens),
      instance_(next_instance.fetch_add(1)) {
  id_limit_ = bpe_.id_limit();
  for (const auto& t : added_) {
    if (t.id < 0)
      throw_bad_input(spec.source + ": added token '" + t.content + "' has negative id " + std::to_string(t.id));
    id_limit_ = std::max(id_limit_, static_cast<size_t>(t.id) + 1);
  }
  added_index_.assign(id_limit_, -1);
  for (size_t i = 0; i < added_.size(); ++i) added_index_[static_cast<size_t>(added_[i].id)] = static_cast<int32_t>(i);
}

std::unique_ptr<Tokenizer> Tokenizer::load(const std::string& path) {
  return std::make_unique<Tokenizer>(load_tokenizer_spec(path));
}

std::vector<Tokenizer::Section> Tokenizer::split_added_tokens(std::string_view text) const {
  std::vector<Section> sections;
  size_t at = 0;
  while (at < text.size()) {
    AddedTokenMatcher::Match m = matcher_.find(text, at);
    size_t plain_end = m.length > 0 ? m.begin : text.size();
    if (plain_end > at) sections.push_back({text.substr(at, plain_end - at), -1});
    if (m.length == 0) break;
    sections.push_back({text.substr(m.begin, m.length), added_[static_cast<size_t>(m.token)].id});
    at = m.begin + m.length;
  }
  return sections;
}

std::string Tokenizer::normalize(std::string_view section) const { return nfc_ ? nfc(section) : std::string(section); }

std::vector<int32_t> Tokenizer::encode(std::string_view text) const {
  require_valid_utf8(text, "encode");
  std::vector<int32_t> ids;
  ids.reserve(text.size() / 3 + 8);  // ~4 bytes per token on English; avoids most regrowth
  for (const Section& s : split_added_tokens(text)) {
    if (s.added_id >= 0) {
      ids.push_back(s.added_id);
    } else {
      encode_section(s.text, &ids);
    }
  }
  return ids;
}

std::vector<int32_t> Tokenizer::encode_plain(std::string_view text) const {
  require_valid_utf8(text, "encode");
  std::vector<int32_t> ids;
  encode_section(text, &ids);
  return ids;
}

void Tokenizer::encode_section(std::string_view section, std::vector<int32_t>* ids) const {
  // Most text is NFC already: then the section is used in place, uncopied.
  if (!nfc_ || !nfc_may_change(section)) {
    encode_words(section, ids);
    return;
  }
  std::string normalized = nfc(section);
  encode_words(normalized, ids);
}

void Tokenizer::encode_words(std::string_view normalized, std::vector<int32_t>* ids) const {
  WordCache& cache = cache_for(instance_);
  splitter_.split(normalized, [&](std::string_view word) {
    if (cache.append(word, ids)) return;
    size_t before = ids->size();
    bpe_.encode_word(word, ids);
    cache.store(word, ids->data() + before, ids->size() - before);
  });
}

std::string Tokenizer::decode(const std::vector<int32_t>& ids, bool skip_special) const {
  std::string bytes;
  for (size_t i = 0; i < ids.size(); ++i) {
    int32_t id = ids[i];
    if (id < 0 || static_cast<size_t>(id) >= id_limit_) {
      throw_bad_input("decode: ids[" + std::to_string(i) + "] = " + std::to_string(id) + " is outside 0.." +
                      std::to_string(id_limit_ - 1));
    }
    int32_t added = added_index_[static_cast<size_t>(id)];
    if (added >= 0) {
      if (!(skip_special && added_[static_cast<size_t>(added)].special))
        bytes += added_[static_cast<size_t>(added)].content;
      continue;
    }
    if (static_cast<size_t>(id) >= bpe_.id_limit() || bpe_.token_bytes(id).empty())
      throw_bad_input("decode: ids[" + std::to_string(i) + "] = " + std::to_string(id) + " is not a token");
    bytes += bpe_.token_bytes(id);
  }
  return to_valid_utf8(bytes);
}

int32_t Tokenizer::added_token_id(std::string_view content) const {
  for (const auto& t : added_) {
    if (t.content == content) return t.id;
  }
  return -1;
}

}  // namespace sensvla::text
