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

// Lines with JSON escapes (decoded by the CLI's own fast path) give the ids
// of the string a JSON parser reads; the input crosses the 1 MiB read
// buffer, and one line is longer than it.
TEST(CliTokenize, EscapedLinesEncodeLikeTheParsedString) {
  const std::vector<std::string> lines = {
      R"("line\nbreak\ttab \"quoted\" back\\slash \/ \b\f\r")", R"("\u00e9t\u00C9 caf\u0065\u0301")",
      R"("\ud83d\ude00 \u4e2d\u6587 \u0000 <|im_start|>\u003c|im_end|>")", R"("plain text, no escapes")", R"("")",
      " \"space around\" "};
  std::string input, expected;
  std::string long_line = "\"";
  for (int i = 0; i < 200000; ++i) long_line += i % 7 == 0 ? "word\\n " : "word ";
  std::vector<std::string> all;
  for (int repeat = 0; repeat < 7000; ++repeat) all.insert(all.end(), lines.begin(), lines.end());
  all.insert(all.begin() + 20000, long_line + "\"");
  for (const auto& l : all) {
    input += l + "\n";
    expected += nlohmann::json(qwen3().encode(nlohmann::json::parse(l).get<std::string>())).dump() + "\n";
  }
  RunResult r = run(tokenize_command(), input);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, expected);
}

TEST(CliTokenize, BadEscapesAreBadInput) {
  for (const char* line : {R"("lone \ud800 surrogate")", R"("bad \x escape")", R"("short \u12")", "\"tab\tinside\"",
                           R"("unterminated \")"}) {
    RunResult r = run(tokenize_command(), "\"ok\"\n" + std::string(line) + "\n");
    EXPECT_EQ(r.exit_code, 2) << line;
    EXPECT_NE(r.err.find("stdin line 2: not valid JSON"), std::string::npos) << line << ": " << r.err;
    // The line before the bad one still comes out.
    EXPECT_EQ(r.out, nlohmann::json(qwen3().encode("ok")).dump() + "\n") << line;
  }
}

TEST(CliTokenize, DecodeReadsJsonArraysWithSpacing) {
  RunResult r = run(tokenize_command(" --decode"), "[9707, 11 ,847 ]\n  [ ]\n[9707]  \n");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "\"Hello, my\"\n\"\"\n\"Hello\"\n");
  for (const char* line : {"[01]", "[1,]", "[1] x", "[1 2]", "[1.5]", "[99999999999]"}) {
    r = run(tokenize_command(" --decode"), std::string(line) + "\n");
    EXPECT_EQ(r.exit_code, 2) << line;
    EXPECT_NE(r.err.find("stdin line 1: "), std::string::npos) << line << ": " << r.err;
  }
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
