// BPE merge order on a tiny hand-made vocabulary (exact expectations), and
// the two fast merge loops against the textbook reference on the real Qwen3
// vocabulary, with random words long enough to reach the heap loop.
#include <gtest/gtest.h>

#include <random>

#include "core/error.h"
#include "text/bpe.h"
#include "text/reference_bpe.h"
#include "text/tokenizer_json.h"
#include "text_test_util.h"

namespace sensvla::text {
namespace {

using testing::tiny_tokenizer_json;

// Pieces (raw bytes) of `word` under the given merges, via the fast loops
// (which must agree with each other) and the reference.
std::vector<std::string> pieces(const std::vector<std::pair<std::string, std::string>>& merges,
                                const std::string& word) {
  TokenizerSpec spec = parse_tokenizer_json(tiny_tokenizer_json(merges).dump(), "tiny");
  BpeModel bpe(spec);
  std::vector<int32_t> ids, heap;
  bpe.encode_word(word, &ids);
  bpe.encode_word_heap(word, &heap);
  EXPECT_EQ(ids, heap) << word;
  if (word.size() <= BpeModel::kScanMaxBytes) {
    std::vector<int32_t> scan;
    bpe.encode_word_scan(word, &scan);
    EXPECT_EQ(scan, heap) << word;
  }
  EXPECT_EQ(ReferenceBpe(spec).encode_word(word), ids) << word;
  std::vector<std::string> out;
  for (int32_t id : ids) out.push_back(bpe.token_bytes(id));
  return out;
}

using Pieces = std::vector<std::string>;

TEST(Bpe, LowerRankMergesFirst) {
  EXPECT_EQ(pieces({{"a", "b"}, {"b", "c"}}, "abc"), (Pieces{"ab", "c"}));
  EXPECT_EQ(pieces({{"b", "c"}, {"a", "b"}}, "abc"), (Pieces{"a", "bc"}));
  EXPECT_EQ(pieces({{"a", "b"}, {"ab", "c"}}, "abc"), (Pieces{"abc"}));
}

TEST(Bpe, TiesGoToTheLeftmostPair) {
  EXPECT_EQ(pieces({{"a", "a"}}, "aaa"), (Pieces{"aa", "a"}));
  EXPECT_EQ(pieces({{"a", "a"}, {"aa", "aa"}}, "aaaaa"), (Pieces{"aaaa", "a"}));
}

TEST(Bpe, UnmergeableBytesStaySingle) {
  EXPECT_EQ(pieces({{"x", "y"}}, "abc"), (Pieces{"a", "b", "c"}));
  EXPECT_EQ(pieces({}, "\xE4\xB8\xAD"), (Pieces{"\xE4", "\xB8", "\xAD"}));
  EXPECT_EQ(pieces({{"a", "b"}}, "a"), (Pieces{"a"}));
}

TEST(Bpe, LongWordsTakeTheHeapPathWithTheSameResult) {
  std::string word(3 * BpeModel::kScanMaxBytes + 1, 'a');
  Pieces expected(word.size() / 4, "aaaa");
  expected.push_back("a");
  EXPECT_EQ(pieces({{"a", "a"}, {"aa", "aa"}}, word), expected);
}

TEST(Bpe, RejectsMergesOfUnknownTokens) {
  auto json = tiny_tokenizer_json({{"a", "b"}});
  json["model"]["merges"].push_back({"ab", "zz"});
  try {
    BpeModel bpe(parse_tokenizer_json(json.dump(), "tiny.json"));
    FAIL() << "accepted a merge with a token outside the vocab";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("tiny.json: model.merges[1]"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("'zz'"), std::string::npos) << e.what();
  }
}

// Random words over bytes that the Qwen3 vocabulary merges a lot (letters,
// spaces, UTF-8 of common CJK and Cyrillic) and raw random bytes.
std::string random_word(std::mt19937* gen, size_t length) {
  static const std::vector<std::string> alphabet = {"a",  "e", "t",  "in", "er", " ", "th", "ing", "s", "中",
                                                    "国", "ь", "ст", "0",  "1",  "!", "\n", "é",   "😀"};
  std::uniform_int_distribution<size_t> pick(0, alphabet.size() - 1);
  std::uniform_int_distribution<int> byte(0, 255);
  std::string word;
  while (word.size() < length) {
    if ((*gen)() % 8 == 0) {
      word.push_back(static_cast<char>(byte(*gen)));
    } else {
      word += alphabet[pick(*gen)];
    }
  }
  return word;
}

TEST(Bpe, FastLoopsMatchTheReferenceOnTheQwen3Vocabulary) {
  TokenizerSpec spec = load_tokenizer_spec(testing::qwen3_tokenizer_path());
  BpeModel bpe(spec);
  ReferenceBpe reference(spec);
  std::mt19937 gen(7);
  for (int i = 0; i < 600; ++i) {
    std::string word = random_word(&gen, 1 + gen() % (i < 400 ? 40 : 300));
    std::vector<int32_t> heap;
    bpe.encode_word_heap(word, &heap);
    std::vector<int32_t> expected = reference.encode_word(word);
    ASSERT_EQ(heap, expected) << "heap loop, word " << i;
    if (word.size() <= BpeModel::kScanMaxBytes) {
      std::vector<int32_t> scan;
      bpe.encode_word_scan(word, &scan);
      ASSERT_EQ(scan, expected) << "scan loop, word " << i;
    }
  }
}

}  // namespace
}  // namespace sensvla::text
