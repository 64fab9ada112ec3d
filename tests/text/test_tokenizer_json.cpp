// Loading tokenizer.json: what is accepted, that everything else is refused
// with a message naming the key, and the encode/decode behaviour on a tiny
// synthetic tokenizer where the expected ids are obvious.
#include <gtest/gtest.h>

#include "core/error.h"
#include "text/reference_unicode.h"
#include "text/tokenizer.h"
#include "text_test_util.h"

namespace sensvla::text {
namespace {

using nlohmann::json;
using testing::tiny_tokenizer_json;

// The error message of loading `j`, or "" if it loads.
std::string load_error(const json& j) {
  try {
    Tokenizer tokenizer(parse_tokenizer_json(j.dump(), "t.json"));
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), Error::Kind::BadInput);
    return e.what();
  }
  return "";
}

bool contains(const std::string& haystack, const std::string& needle) {
  return haystack.find(needle) != std::string::npos;
}

TEST(TokenizerJson, AcceptsTheSupportedShape) { EXPECT_EQ(load_error(tiny_tokenizer_json({{"a", "b"}})), ""); }

// transformers 5 re-saves tokenizer.json with the decoder's and the
// post-processor's ByteLevel flags set to true: same ids, same text.
TEST(TokenizerJson, AcceptsByteLevelOffsetFlagsOnDecoderAndPostProcessor) {
  json plain = tiny_tokenizer_json({{"a", "b"}});
  json resaved = plain;
  for (const char* key : {"decoder", "post_processor"}) {
    resaved[key] = {{"type", "ByteLevel"}, {"add_prefix_space", true}, {"trim_offsets", true}, {"use_regex", true}};
  }
  Tokenizer a(parse_tokenizer_json(plain.dump(), "plain.json"));
  Tokenizer b(parse_tokenizer_json(resaved.dump(), "resaved.json"));
  for (const std::string text : {"ab ab", " a  b\n", "<|im_start|>ba"}) {
    EXPECT_EQ(a.encode(text), b.encode(text)) << text;
    EXPECT_EQ(a.decode(a.encode(text)), b.decode(b.encode(text))) << text;
  }
  resaved["decoder"]["trim_offsets"] = "yes";
  EXPECT_TRUE(contains(load_error(resaved), "decoder.trim_offsets: expected a boolean")) << load_error(resaved);
}

TEST(TokenizerJson, RejectsOtherNormalizers) {
  json j = tiny_tokenizer_json({});
  j["normalizer"] = {{"type", "NFKC"}};
  std::string e = load_error(j);
  EXPECT_TRUE(contains(e, "t.json: normalizer: expected type \"NFC\"")) << e;
  EXPECT_TRUE(contains(e, "NFKC")) << e;
}

TEST(TokenizerJson, RejectsOtherPreTokenizers) {
  json j = tiny_tokenizer_json({});
  j["pre_tokenizer"] = {{"type", "ByteLevel"}, {"add_prefix_space", false}, {"use_regex", true}};
  EXPECT_TRUE(contains(load_error(j), "pre_tokenizer: expected type \"Sequence\""));
  j = tiny_tokenizer_json({});
  j["pre_tokenizer"]["pretokenizers"][0]["behavior"] = "Removed";
  EXPECT_TRUE(contains(load_error(j), "pre_tokenizer.pretokenizers[0].behavior: expected \"Isolated\""));
  j = tiny_tokenizer_json({});
  j["pre_tokenizer"]["pretokenizers"][1]["add_prefix_space"] = true;
  EXPECT_TRUE(contains(load_error(j), "pre_tokenizer.pretokenizers[1].add_prefix_space"));
}

TEST(TokenizerJson, RejectsOtherModelsAndOptions) {
  json j = tiny_tokenizer_json({});
  j["model"]["type"] = "WordPiece";
  EXPECT_TRUE(contains(load_error(j), "model: expected type \"BPE\""));
  j = tiny_tokenizer_json({});
  j["model"]["dropout"] = 0.1;
  EXPECT_TRUE(contains(load_error(j), "model.dropout"));
  j = tiny_tokenizer_json({});
  j["model"]["byte_fallback"] = true;
  EXPECT_TRUE(contains(load_error(j), "model.byte_fallback"));
  j = tiny_tokenizer_json({});
  j["truncation"] = {{"max_length", 8}};
  EXPECT_TRUE(contains(load_error(j), "truncation: expected null"));
  j = tiny_tokenizer_json({});
  j["added_tokens"][0]["lstrip"] = true;
  EXPECT_TRUE(contains(load_error(j), "added_tokens[0].lstrip: expected false"));
}

// Classes that would use PCRE2's own Unicode tables, not the reference's,
// are refused with their offset; \p{L}, \p{N}, \s and \S are rewritten.
TEST(TokenizerJson, RefusesRegexClassesNotAlignedWithTheReference) {
  for (const auto& [pattern, message] : std::vector<std::pair<std::string, std::string>>{
           {"\\d+", "\\d at pattern offset 0 is not supported"},
           {"a|\\w", "\\w at pattern offset 2"},
           {"\\p{Lu}+", "\\p{Lu} at pattern offset 0"},
           {"[[:alpha:]]", "[:alpha:] at pattern offset 1"},
           {"[^\\S]", "\\S inside a class"},
           {"[\\P{L}]", "\\P{L} at pattern offset 1"},
           {"\\bx", "\\b at pattern offset 0"}}) {
    json j = tiny_tokenizer_json({});
    j["pre_tokenizer"]["pretokenizers"][0]["pattern"]["Regex"] = pattern;
    EXPECT_TRUE(contains(load_error(j), message)) << pattern << ": " << load_error(j);
  }
  // Outside a class each becomes a class; inside, its items join the class.
  const std::string space = align_pattern_with_reference("\\s");
  const std::string letters = align_pattern_with_reference("\\p{L}");
  const std::string numbers = align_pattern_with_reference("\\p{N}");
  auto items = [](const std::string& cls) { return cls.substr(1, cls.size() - 2); };
  EXPECT_EQ(space, "[\\x{9}-\\x{D}\\x{20}\\x{85}\\x{A0}\\x{1680}\\x{2000}-\\x{200A}\\x{2028}-\\x{2029}\\x{202F}\\x{205F}"
                   "\\x{3000}]");  // White_Space: no U+180E
  EXPECT_EQ(letters.rfind("[\\p{L}\\x{1C89}-\\x{1C8A}", 0), 0u) << letters;
  EXPECT_EQ(numbers.rfind("[\\p{N}\\x{10D40}-\\x{10D49}", 0), 0u) << numbers;
  EXPECT_EQ(align_pattern_with_reference("\\S"), "[^" + items(space) + "]");
  EXPECT_EQ(align_pattern_with_reference("a\\pL+\\x{41}"), "a" + letters + "+\\x{41}");
  EXPECT_EQ(align_pattern_with_reference("[^\\s\\p{N}]"), "[^" + items(space) + items(numbers) + "]");
  EXPECT_EQ(align_pattern_with_reference("[\\]\\s]"), "[\\]" + items(space) + "]");  // an escaped ] stays in the class
  EXPECT_EQ(align_pattern_with_reference("[]\\s]"), "[]" + items(space) + "]");      // so does a leading one
}

// The splitter runs the pattern with the newer letters only on text that
// holds one; the screen must not miss any.
TEST(TokenizerJson, ScreensForLettersNewerThanPcre2) {
  EXPECT_FALSE(has_newer_letters("plain ascii, \u00dcn\u00efc\u00f6d\u00e9, \u4e2d\u6587, \ud55c\uad6d\uc5b4, \U0001f600"));
  EXPECT_FALSE(has_newer_letters("\u1c88\u1c8b\ua7ca\ua7dd"));  // next to the new ones
  EXPECT_TRUE(has_newer_letters("x\U00031350"));                 // CJK Extension H
  EXPECT_TRUE(has_newer_letters("\u1c89"));                      // Cyrillic, 16.0
  EXPECT_TRUE(has_newer_letters("ab\ua7dc"));
  EXPECT_TRUE(has_newer_letters("1\U00010D40"));                 // a Garay digit
}

TEST(TokenizerJson, RejectsBadRegexAndBadJson) {
  json j = tiny_tokenizer_json({});
  j["pre_tokenizer"]["pretokenizers"][0]["pattern"]["Regex"] = "(unclosed";
  EXPECT_TRUE(contains(load_error(j), "pre-tokenizer regex does not compile at pattern offset 9"));
  try {
    parse_tokenizer_json("{\"model\": [1, 2", "broken.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_TRUE(contains(e.what(), "broken.json: not valid JSON at byte")) << e.what();
  }
}

TEST(TokenizerJson, OldStringMergesEqualPairMerges) {
  json pairs = tiny_tokenizer_json({{"h", "e"}, {" ", "w"}});
  json strings = pairs;
  strings["model"]["merges"] = {"h e", "Ġ w"};
  Tokenizer a(parse_tokenizer_json(pairs.dump(), "pairs"));
  Tokenizer b(parse_tokenizer_json(strings.dump(), "strings"));
  EXPECT_EQ(a.encode("he we"), b.encode("he we"));
  EXPECT_EQ(a.encode("he we"), (std::vector<int32_t>{256, 257, 'e'}));  // "he" | " w" "e"
}

TEST(TinyTokenizer, AddedTokensMatchLeftmostLongest) {
  Tokenizer t(parse_tokenizer_json(tiny_tokenizer_json({}).dump(), "tiny"));
  EXPECT_EQ(t.encode("<|end|>"), (std::vector<int32_t>{1000}));
  EXPECT_EQ(t.encode("a<|end|>xy"), (std::vector<int32_t>{'a', 1001, 'y'}));
  EXPECT_EQ(t.encode("<|end|><|end|>"), (std::vector<int32_t>{1000, 1000}));
  EXPECT_EQ(t.encode("<|end|"), (std::vector<int32_t>{'<', '|', 'e', 'n', 'd', '|'}));
}

TEST(TinyTokenizer, EncodePlainTreatsAddedTokensAsText) {
  Tokenizer t(parse_tokenizer_json(tiny_tokenizer_json({}).dump(), "tiny"));
  EXPECT_EQ(t.encode_plain("<|end|>"), (std::vector<int32_t>{'<', '|', 'e', 'n', 'd', '|', '>'}));
  EXPECT_EQ(t.decode(t.encode_plain("a<|end|>")), "a<|end|>");
}

TEST(TinyTokenizer, DecodeSkipsOnlySpecialTokensWhenAsked) {
  Tokenizer t(parse_tokenizer_json(tiny_tokenizer_json({}).dump(), "tiny"));
  std::vector<int32_t> ids = t.encode("a<|end|>b<|end|>x");
  EXPECT_EQ(t.decode(ids), "a<|end|>b<|end|>x");
  EXPECT_EQ(t.decode(ids, /*skip_special=*/true), "ab<|end|>x");  // <|end|>x is not special
}

TEST(TinyTokenizer, EncodeRefusesIllFormedUtf8WithTheOffset) {
  Tokenizer t(parse_tokenizer_json(tiny_tokenizer_json({}).dump(), "tiny"));
  try {
    t.encode("fine\xC3(");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "encode: invalid UTF-8 at byte offset 4 (byte 0xC3)");
  }
}

TEST(TinyTokenizer, DecodeRefusesUnknownIds) {
  Tokenizer t(parse_tokenizer_json(tiny_tokenizer_json({}).dump(), "tiny"));
  EXPECT_THROW(t.decode({5000}), Error);
  EXPECT_THROW(t.decode({-1}), Error);
  EXPECT_THROW(t.decode({500}), Error);  // below the limit but neither vocab nor added
}

}  // namespace
}  // namespace sensvla::text
