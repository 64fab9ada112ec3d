// `sensvla tokenize` as a user runs it: JSON lines in, JSON lines out, the
// --decode and --json modes, and one-line errors with exit status 2.
#include <gtest/gtest.h>

#include "text_test_util.h"

namespace sensvla::testing {
namespace {

std::string tokenize_command(const std::string& flags = "") {
  return sensvla_binary() + " tokenize --tokenizer '" + qwen3_tokenizer_path() + "'" + flags;
}

TEST(CliTokenize, EncodesOneArrayPerLine) {
  RunResult r = run(tokenize_command(), "\"Hello, my dog is cute\"\n\"<|im_start|>user\\nHi<|im_end|>\"\n\"\"\n");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "[9707,11,847,5562,374,18838]\n[151644,872,198,13048,151645]\n[]\n");
}

TEST(CliTokenize, DecodesArraysBackToStrings) {
  RunResult r = run(tokenize_command(" --decode"), "[9707,11,847,5562,374,18838]\n[151644,872,198,13048,151645]\n");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "\"Hello, my dog is cute\"\n\"<|im_start|>user\\nHi<|im_end|>\"\n");
  r = run(tokenize_command(" --decode --skip-special"), "[151644,872,198,13048,151645]\n");
  EXPECT_EQ(r.out, "\"user\\nHi\"\n");
}

TEST(CliTokenize, JsonModeWritesOneDocument) {
  RunResult r = run(tokenize_command(" --json"), "\"Hi\"\n\"a b\"\n");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  nlohmann::json doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["lines"], 2);
  EXPECT_EQ(doc["tokens"], 3);
  EXPECT_EQ(doc["ids"], nlohmann::json::parse("[[13048],[64,293]]"));
}

TEST(CliTokenize, JsonDecodeCollectsTexts) {
  RunResult r = run(tokenize_command(" --decode --json"), "[13048]\n[64,293]\n");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  nlohmann::json doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["texts"], nlohmann::json::parse("[\"Hi\", \"a b\"]"));
}

TEST(CliTokenize, MalformedLineIsBadInputWithItsNumber) {
  RunResult r = run(tokenize_command(), "\"fine\"\nnot json\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("stdin line 2: "), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  r = run(tokenize_command(), "[1, 2]\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("stdin line 1: expected a JSON string"), std::string::npos) << r.err;
  r = run(tokenize_command(" --decode"), "[1, -5]\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("stdin line 1"), std::string::npos) << r.err;
}

TEST(CliTokenize, InvalidUtf8NamesLineAndOffset) {
  RunResult r = run(tokenize_command(), "\"ok\"\n\"ab\xFF\"\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("stdin line 2: invalid UTF-8 at byte offset 3"), std::string::npos) << r.err;
}

TEST(CliTokenize, MissingTokenizerFileIsBadInput) {
  RunResult r = run(sensvla_binary() + " tokenize --tokenizer /nonexistent/tokenizer.json", "\"x\"\n");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("/nonexistent/tokenizer.json"), std::string::npos) << r.err;
}

TEST(CliTokenize, HelpDescribesTheFlags) {
  RunResult r = run(sensvla_binary() + " tokenize --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* flag : {"--tokenizer", "--decode", "--json", "--skip-special"}) {
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
  }
}

}  // namespace
}  // namespace sensvla::testing
