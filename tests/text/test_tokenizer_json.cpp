// Loading tokenizer.json: what is accepted, that everything else is refused
// with a message naming the key, and the encode/decode behaviour on a tiny
// synthetic tokenizer where the expected ids are obvious.
#include <gtest/gtest.h>

#include "core/error.h"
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
