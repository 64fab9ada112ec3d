// `sensvla vlm make-random` and `sensvla vlm check` run as a user runs them:
// the checkpoint written is one the strict loader accepts, --json parses,
// bad input is a one-line error with exit status 2.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "test_util.h"

namespace sensvla {
namespace {

using testing::run;
using testing::sensvla_binary;
using testing::TempDir;

TEST(CliVlm, MakeRandomThenCheckTruncated) {
  TempDir dir;
  std::string out = dir.file("tiny");
  auto r =
      run(sensvla_binary() + " vlm make-random --preset qwen3vl-tiny --out " + out + " --shards 2 --seed 3 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["text_layers"], 4);
  EXPECT_EQ(j["files"].size(), 2u);
  for (const char* f : {"config.json", "preprocessor_config.json", "model.safetensors.index.json"})
    EXPECT_TRUE(std::filesystem::exists(out + "/" + f)) << f;

  r = run(sensvla_binary() + " vlm check " + out + " --layers 3 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["n_layers"], 3);
  EXPECT_EQ(j["dropped_tensors"], 11);
  EXPECT_TRUE(j["unused"].empty());

  r = run(sensvla_binary() + " vlm check " + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("4 of 4 decoder blocks"), std::string::npos) << r.out;
}

TEST(CliVlm, BadInputExitsWithTwo) {
  TempDir dir;
  auto r = run(sensvla_binary() + " vlm make-random --preset huge --out " + dir.file("x"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--preset: expected tiny or 2b, found 'huge'"), std::string::npos) << r.err;
  r = run(sensvla_binary() + " vlm check " + dir.file("missing"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  r = run(sensvla_binary() + " vlm make-random --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("--json"), std::string::npos);
}

}  // namespace
}  // namespace sensvla
