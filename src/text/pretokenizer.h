// The Split pre-tokeniser with "Isolated" behaviour: the regex from
// tokenizer.json (compiled by PCRE2 with UTF, UCP and JIT) cuts normalised
// text into words; every match is a word, and so is any gap between matches.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <string_view>

struct pcre2_real_code_8;

namespace sensvla::text {

class RegexSplitter {
 public:
  // Throws BadInput naming the pattern offset if PCRE2 rejects the pattern.
  explicit RegexSplitter(const std::string& pattern);
  ~RegexSplitter();
  RegexSplitter(const RegexSplitter&) = delete;
  RegexSplitter& operator=(const RegexSplitter&) = delete;

  // Calls on_word for each word of well-formed UTF-8 `text`, in order; the
  // words concatenate to the text. Thread-safe (match state is per call).
  void split(std::string_view text, const std::function<void(std::string_view)>& on_word) const;

  // Same, collected (for tests and the reference pipeline).
  std::vector<std::string_view> split(std::string_view text) const;

  const std::string& pattern() const { return pattern_; }
  bool jit() const { return jit_; }

 private:
  std::string pattern_;
  pcre2_real_code_8* code_ = nullptr;
  bool jit_ = false;
};

}  // namespace sensvla::text
