// The Split pre-tokeniser with "Isolated" behaviour: the regex from
// tokenizer.json, its \p{L}, \p{N} and \s aligned with the Unicode tables of
// Hugging Face tokenizers (reference_unicode.h) and compiled by PCRE2 with
// UTF, UCP and JIT, cuts normalised text into words; every match is a word,
// and so is any gap between matches.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>

struct pcre2_real_code_8;

namespace sensvla::text {

class RegexSplitter {
 public:
  // Throws BadInput naming the pattern offset if PCRE2 rejects the pattern
  // or it uses a class that cannot be aligned with the reference.
  explicit RegexSplitter(const std::string& pattern);
  ~RegexSplitter();
  RegexSplitter(const RegexSplitter&) = delete;
  RegexSplitter& operator=(const RegexSplitter&) = delete;

  // Calls on_word for each word of well-formed UTF-8 `text`, in order; the
  // words concatenate to the text. Thread-safe (match state is per call).
  void split(std::string_view text, const std::function<void(std::string_view)>& on_word) const;

  // Same, collected (for tests and the reference pipeline).
  std::vector<std::string_view> split(std::string_view text) const;

  const std::string& pattern() const { return pattern_; }                    // as in tokenizer.json
  const std::string& compiled_pattern() const { return compiled_pattern_; }  // what PCRE2 runs
  bool jit() const { return jit_; }

 private:
  std::string pattern_;
  std::string compiled_pattern_;
  pcre2_real_code_8* code_ = nullptr;        // compiled_pattern_
  pcre2_real_code_8* plain_code_ = nullptr;  // the same without the newer letters (reference_unicode.h)
  bool jit_ = false;
};

}  // namespace sensvla::text
