// The Qwen3 tokenizer: text -> ids and back, identical to Hugging Face
// `tokenizers` (and the JS reference) for the tokenizer.json it loads.
//
// encode: validate UTF-8 -> cut out added tokens (leftmost-longest) -> per
// plain section: NFC -> regex pre-tokeniser -> byte-level BPE per word.
// No BOS/EOS is added (Qwen3 has none). Ids are int32 because the largest
// (151668) is far from the limit and the model embeds int64 anyway.
//
// Thread-safety: a Tokenizer is immutable after load; encode() and decode()
// may run concurrently. The word -> ids cache is per thread (see .cpp): about
// 8 MB per encoding thread, and a thread that alternates between two
// tokenizers clears it at every switch.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "text/added_tokens.h"
#include "text/bpe.h"
#include "text/pretokenizer.h"
#include "text/tokenizer_json.h"

namespace sensvla::text {

class Tokenizer {
 public:
  explicit Tokenizer(const TokenizerSpec& spec);
  // Loads tokenizer.json; throws BadInput on unsupported or malformed files.
  static std::unique_ptr<Tokenizer> load(const std::string& path);

  // Ids of `text` (UTF-8; ill-formed input throws BadInput with the byte offset).
  std::vector<int32_t> encode(std::string_view text) const;
  // Same, with added tokens treated as plain text (for text that must not
  // smuggle control tokens in, e.g. a task prompt).
  std::vector<int32_t> encode_plain(std::string_view text) const;
  // Text of ids; bytes that do not form UTF-8 become U+FFFD. Unknown ids
  // throw BadInput. skip_special drops added tokens marked special.
  std::string decode(const std::vector<int32_t>& ids, bool skip_special = false) const;

  // The pipeline's stages, exposed for tests and the reference pipeline.
  struct Section {
    std::string_view text;  // plain text (added_token < 0) or the token's content
    int32_t added_id = -1;  // id of the added token, or -1
  };
  std::vector<Section> split_added_tokens(std::string_view text) const;
  std::string normalize(std::string_view section) const;  // NFC, or a copy
  const RegexSplitter& pre_tokenizer() const { return splitter_; }
  const BpeModel& bpe() const { return bpe_; }

  // Id of an added token by content (e.g. "<|image_pad|>"), or -1.
  int32_t added_token_id(std::string_view content) const;
  // Every id this tokenizer can emit is below this.
  size_t id_limit() const { return id_limit_; }

 private:
  void encode_section(std::string_view section, std::vector<int32_t>* ids) const;
  void encode_words(std::string_view normalized, std::vector<int32_t>* ids) const;

  BpeModel bpe_;
  RegexSplitter splitter_;
  bool nfc_;
  std::vector<AddedToken> added_;
  AddedTokenMatcher matcher_;
  std::vector<int32_t> added_index_;  // id -> index into added_, or -1
  size_t id_limit_ = 0;
  uint64_t instance_;  // tells per-thread caches which tokenizer they hold
};

}  // namespace sensvla::text
