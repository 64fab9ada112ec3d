// Parity with Hugging Face `tokenizers`, the Rust library the Qwen3 models
// were trained with, loading the same tokenizer.json (label `interop`;
// scripts/reference/tokenizer_hf.py runs it from the pinned Python
// environment). Encoding is compared on the golden corpus, on seeded random
// strings drawn from a pool of tricky pieces (every White_Space character,
// NEL and BOM among them, controls, marks, CJK, emoji sequences, added
// tokens and their fragments, case-folding traps, long runs), on random code
// points from every plane, and on every code point once in a few contexts;
// decoding on random id sequences, with and without skip_special_tokens.
// Skips when the build has no Python environment (scripts/setup.sh).
#include <gtest/gtest.h>

#include <random>

#include "text/utf8.h"
#include "text_test_util.h"

namespace sensvla::testing {
namespace {

using nlohmann::json;

#define SKIP_WITHOUT_PYTHON() \
  if (reference_python().empty()) GTEST_SKIP() << "no pinned Python environment (run scripts/setup.sh)"

// Runs tokenizer_hf.py in `mode` over `inputs` (one JSON value per line) and
// returns one JSON value per input.
std::vector<json> hf(const std::string& mode, const std::vector<json>& inputs) {
  std::string stdin_text;
  for (const auto& v : inputs) stdin_text += v.dump() + "\n";
  RunResult r = run_reference("tokenizer_hf.py '" + qwen3_tokenizer_path() + "' " + mode, stdin_text);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  std::vector<json> out;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) out.push_back(json::parse(line));
  EXPECT_EQ(out.size(), inputs.size()) << r.err;
  return out;
}

// Encodes every string with both and reports the first few differences with
// the Rust pre-tokeniser's words, which usually say what went wrong.
void expect_same_ids(const std::vector<std::string>& strings) {
  std::vector<json> theirs = hf("encode", std::vector<json>(strings.begin(), strings.end()));
  ASSERT_EQ(theirs.size(), strings.size());
  std::vector<size_t> bad;
  for (size_t i = 0; i < strings.size(); ++i) {
    if (qwen3().encode(strings[i]) != theirs[i].get<std::vector<int32_t>>()) bad.push_back(i);
  }
  for (size_t k = 0; k < bad.size() && k < 5; ++k) {
    const std::string& s = strings[bad[k]];
    const std::string normalized = qwen3().normalize(s);
    std::vector<std::string> ours_words;
    for (auto w : qwen3().pre_tokenizer().split(normalized)) ours_words.emplace_back(w);
    ADD_FAILURE() << json(s).dump() << "\n  ours " << json(qwen3().encode(s)).dump() << "\n  rust "
                  << theirs[bad[k]].dump() << "\n  our words  " << json(ours_words).dump() << "\n  rust words "
                  << hf("pretokenize", {json(s)}).at(0).dump();
  }
  EXPECT_EQ(bad.size(), 0u) << "of " << strings.size() << " strings";
}

std::string utf8(char32_t cp) {
  std::string s;
  text::append_utf8(&s, cp);
  return s;
}

// Pieces that probe the regex classes, the contraction alternative under
// (?i:...), NFC, the added-token matcher and the byte-level alphabet.
const std::vector<std::string>& pool() {
  static const std::vector<std::string> pieces = [] {
    std::vector<std::string> p = {
        // Latin, contractions and case-folding traps ('ſ folds to 's, K to k).
        "a", "Z", "x", "s", "S", "ll", "LL", "re", "VE", "'", "’", "ʼ", "'s", "'S", "'ſ", "'ll", "'LL", "'ĺl", "'D",
        "\u212a", "\u0130", "ß", "ﬅ", "ﬆ", "ǅ", "é", "e\u0301", "\u212b", "\u2126", "Ǆ",
        // Other scripts, with marks that NFC reorders or composes.
        "ж", "Ж", "ع", "\u064e", "ह", "\u093c", "\u094d", "ก", "\u0e31", "ש", "\u05b4", "ω", "\u0345", "ა", "ሀ", "ཀ",
        "\u0f71\u0f72", "\u1e0b\u0323", "q\u0307\u0323",
        // CJK, kana, Hangul syllables and conjoining jamo (NFC composes L V T).
        "中", "の", "カ", "ｶ", "한", "\u1100", "\u1161", "\u11a8", "\uf900", "\U00020000", "\u3005",
        // Digits and numbers of several systems.
        "0", "1", "9", "٣", "१", "１", "²", "½", "Ⅻ", "①", "\U0001d7ce",
        // Every White_Space character, and near-whitespace ones that are not.
        " ", "  ", "\t", "\n", "\r", "\r\n", "\u000b", "\u000c", "\u0085", "\u00a0", "\u1680", "\u2000", "\u2007",
        "\u200a", "\u2028", "\u2029", "\u202f", "\u205f", "\u3000", "\u180e", "\u200b", "\u200c", "\u2060", "\ufeff",
        " \u0085 ", "\ufeff ", " \ufeff", "\u0085\n",
        // Controls.
        std::string(1, '\0'), "\u0001", "\u001b", "\u001f", "\u007f", "\u0080", "\u009f", "\u00ad",
        // Punctuation and symbols.
        "!", "?", ".", ",", "-", "_", "(", "\"", "#", "<", "|", ">", "/", "\\", "...", "$", "€", "©", "™", "→",
        // Emoji: modifiers, ZWJ sequences, flags, keycaps, tag sequences.
        "😀", "👍", "\U0001f3fd", "\u200d", "\ufe0f", "🇩", "🇪", "1\ufe0f\u20e3", "👨\u200d👩\u200d👧",
        "\U0001f3f4\U000e0067\U000e0062\U000e0073\U000e0063\U000e0074\U000e007f",
        // Added tokens, near misses and fragments.
        "<|im_start|>", "<|im_end|>", "<|endoftext|>", "<|image_pad|>", "<think>", "</think>", "<tool_call>",
        "<|fim_prefix|>", "<|im_start|", "<|im_", "_end|>", "<|", "|>", "<|IM_START|>", "<think", "<<|im_end|>>",
        // Valid UTF-8 that looks wrong: replacement and noncharacters, private
        // use, byte-level alphabet letters, mojibake, escapes spelled out.
        "\ufffd", "\ufffe", "\uffff", "\ufdd0", "\U0010ffff", "\ue000", "\U000f0000", "Ġ", "Ċ", "Ã©", "Ã", "Â",
        "\\xC3\\xA9", "\\u0085", "\\ud800", "%C3%A9", "&#133;"};
    return p;
  }();
  return pieces;
}

std::vector<std::string> pool_strings(size_t count, uint32_t seed) {
  std::mt19937 gen(seed);
  std::vector<std::string> out;
  for (size_t i = 0; i < count; ++i) {
    std::string s;
    for (size_t n = 1 + gen() % 24; n > 0; --n) {
      const std::string& piece = pool()[gen() % pool().size()];
      // Now and then a run: long whitespace, and words past the scan loop's
      // 64 bytes and the word cache's 256.
      size_t repeat = gen() % 16 == 0 ? 2 + gen() % 80 : 1;
      for (size_t r = 0; r < repeat; ++r) s += piece;
      if (gen() % 6 == 0) s += static_cast<char>(0x20 + gen() % 95);  // printable ASCII
    }
    out.push_back(s);
  }
  return out;
}

// Any scalar value; planes weighted towards the assigned ones.
char32_t random_code_point(std::mt19937& gen) {
  for (;;) {
    uint32_t r = gen() % 100;
    char32_t cp = r < 3    ? gen() % 0x80
                  : r < 60 ? gen() % 0x10000
                  : r < 80 ? 0x10000 + gen() % 0x10000
                  : r < 92 ? 0x20000 + gen() % 0x20000
                           : gen() % 0x110000;
    if (cp < 0xD800 || cp > 0xDFFF) return cp;
  }
}

std::vector<std::string> code_point_strings(size_t count, uint32_t seed) {
  std::mt19937 gen(seed);
  std::vector<std::string> out;
  for (size_t i = 0; i < count; ++i) {
    std::string s;
    for (size_t n = 1 + gen() % 16; n > 0; --n) {
      s += utf8(random_code_point(gen));
      if (gen() % 3 == 0) s += pool()[gen() % pool().size()];
    }
    out.push_back(s);
  }
  return out;
}

TEST(Qwen3HfParity, CorpusMatchesRust) {
  SKIP_WITHOUT_PYTHON();
  std::vector<std::string> corpus = corpus_strings(source_path("tests/data/tokenizer_corpus.jsonl"));
  ASSERT_GE(corpus.size(), 1000u);
  expect_same_ids(corpus);
}

TEST(Qwen3HfParity, RandomStringsMatchRust) {
  SKIP_WITHOUT_PYTHON();
  expect_same_ids(pool_strings(4000, 20261224));
}

TEST(Qwen3HfParity, RandomCodePointsMatchRust) {
  SKIP_WITHOUT_PYTHON();
  expect_same_ids(code_point_strings(2000, 36));
}

// Every scalar value once, in contexts that show whether it is a letter
// (joins "a"), a number, whitespace (takes the space before it), and whether
// NFC composes it with a following mark or with the letter before it.
TEST(Qwen3HfParity, EveryCodePointMatchesRust) {
  SKIP_WITHOUT_PYTHON();
  std::vector<std::string> strings;
  std::string s;
  for (char32_t cp = 0; cp <= 0x10FFFF; ++cp) {
    if (cp >= 0xD800 && cp <= 0xDFFF) continue;
    const std::string c = utf8(cp);
    s += "a" + c + "b " + c + "\u0301" + c + "1" + c + " \n";
    if (cp % 64 == 63) {
      strings.push_back(std::move(s));
      s.clear();
    }
  }
  strings.push_back(s);
  expect_same_ids(strings);
}

// NEL (U+0085) is White_Space and BOM (U+FEFF) is not, for the Rust library
// as for us: the two characters on which JavaScript's \s disagrees (see
// docs/tokenizer.md), so the JS golden corpus cannot settle them.
TEST(Qwen3HfParity, NelIsWhitespaceAndBomIsNotAsInRust) {
  SKIP_WITHOUT_PYTHON();
  const std::vector<std::string> strings = {"x  \u0085 'y", "a  \ufeffb", "a \u0085\u0085b", "\ufeff hi", "a\u0085",
                                            "\u0085", "\ufeff", "\ufeff\ufeff  \u0085\u0085  x", "a \ufeff\n\u0085b"};
  std::vector<json> words = hf("pretokenize", std::vector<json>(strings.begin(), strings.end()));
  ASSERT_EQ(words.size(), strings.size());
  for (size_t i = 0; i < strings.size(); ++i) {
    std::vector<std::string> ours;
    for (auto w : qwen3().pre_tokenizer().split(strings[i])) ours.emplace_back(w);
    EXPECT_EQ(json(ours), words[i]) << json(strings[i]).dump();
  }
  EXPECT_EQ(words[0], json({"x", "  \u0085", " '", "y"}));
  EXPECT_EQ(words[1], json({"a", " ", " \ufeff", "b"}));
  expect_same_ids(strings);
}

// Random ids over the whole vocabulary and the added tokens, and runs of
// single-byte tokens that form, split and break UTF-8 sequences; decoded
// with and without skip_special_tokens.
TEST(Qwen3HfParity, DecodeMatchesRust) {
  SKIP_WITHOUT_PYTHON();
  std::mt19937 gen(85);
  const int32_t limit = static_cast<int32_t>(qwen3().id_limit());
  std::vector<int32_t> byte_ids;
  for (int b = 0x80; b < 0x100; ++b) byte_ids.push_back(qwen3().bpe().token_id(std::string(1, static_cast<char>(b))));
  std::vector<json> sequences;
  for (int i = 0; i < 1500; ++i) {
    std::vector<int32_t> ids;
    for (size_t n = gen() % 16; n > 0; --n) {
      uint32_t r = gen() % 10;
      ids.push_back(r < 2 ? 151643 + static_cast<int32_t>(gen() % 26)
                    : r < 5 ? byte_ids[gen() % byte_ids.size()]
                            : static_cast<int32_t>(gen() % static_cast<uint32_t>(limit)));
    }
    sequences.push_back(ids);
  }
  for (const std::string& s : pool_strings(300, 7)) sequences.push_back(qwen3().encode(s));
  std::vector<json> theirs = hf("decode", sequences);
  ASSERT_EQ(theirs.size(), sequences.size());
  size_t mismatches = 0;
  for (size_t i = 0; i < sequences.size(); ++i) {
    const auto ids = sequences[i].get<std::vector<int32_t>>();
    json ours = {qwen3().decode(ids, false), qwen3().decode(ids, true)};
    if (ours != theirs[i] && ++mismatches <= 5) {
      ADD_FAILURE() << sequences[i].dump() << "\n  ours " << ours.dump() << "\n  rust " << theirs[i].dump();
    }
  }
  EXPECT_EQ(mismatches, 0u) << "of " << sequences.size() << " sequences";
}

}  // namespace
}  // namespace sensvla::testing
