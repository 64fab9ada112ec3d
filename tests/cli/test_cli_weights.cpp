// `sensvla weights inspect` and the CLI conventions every command shares:
// --help, --version, one-line errors with exit status 2, --json that parses.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include "core/safetensors.h"
#include "core/sha256.h"
#include "test_util.h"

namespace sensvla {
namespace {

using testing::run;
using testing::sensvla_binary;
using testing::TempDir;

std::string make_checkpoint(const TempDir& dir) {
  std::string path = dir.file("model.safetensors");
  save_safetensors(path,
                   {{"model.visual.pos_embed.weight", torch::arange(12, torch::kFloat32).reshape({3, 4})},
                    {"model.language_model.norm.weight", torch::ones({8}, torch::kBFloat16)},
                    {"step", torch::tensor(int64_t{7})}},
                   {{"format", "pt"}});
  return path;
}

}  // namespace

TEST(CliWeights, HumanSummary) {
  TempDir dir;
  std::string path = make_checkpoint(dir);
  auto r = run(sensvla_binary() + " weights inspect --verbose " + path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("3 tensors, 21 parameters, 72 bytes in 1 file(s)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("model.visual.pos_embed.weight"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[3, 4]"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("metadata format = \"pt\""), std::string::npos) << r.out;
}

TEST(CliWeights, JsonWithChecksumsMatchesTheBytes) {
  TempDir dir;
  std::string path = make_checkpoint(dir);
  auto r = run(sensvla_binary() + " weights inspect --json --checksum " + dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["tensors"], 3);
  EXPECT_EQ(doc["parameters"], 21);
  EXPECT_EQ(doc["bytes_by_dtype"]["F32"], 48);
  EXPECT_EQ(doc["bytes_by_dtype"]["BF16"], 16);
  EXPECT_EQ(doc["bytes_by_dtype"]["I64"], 8);
  ASSERT_EQ(doc["entries"].size(), 3u);
  auto expected = torch::arange(12, torch::kFloat32);
  std::string digest = sha256_hex(expected.data_ptr(), 48);
  bool found = false;
  for (const auto& e : doc["entries"]) {
    if (e["name"] == "model.visual.pos_embed.weight") {
      EXPECT_EQ(e["sha256"], digest);
      EXPECT_EQ(e["shape"], nlohmann::json::array({3, 4}));
      found = true;
    }
  }
  EXPECT_TRUE(found);
}

TEST(CliWeights, CorruptFileIsOneLineAndExitTwo) {
  TempDir dir;
  std::string path = make_checkpoint(dir);
  std::string bytes = testing::read_bytes(path);
  testing::write_bytes(path, bytes.substr(0, bytes.size() - 5));  // truncated data section
  auto r = run(sensvla_binary() + " weights inspect " + path);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(r.out.empty()) << r.out;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("past the data section"), std::string::npos) << r.err;
}

TEST(CliWeights, MissingFileIsExitTwo) {
  auto r = run(sensvla_binary() + " weights inspect /nonexistent/model.safetensors");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("/nonexistent/model.safetensors: cannot open"), std::string::npos) << r.err;
}

TEST(Cli, HelpVersionAndBadFlags) {
  auto help = run(sensvla_binary() + " --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("weights"), std::string::npos) << help.out;
  auto sub_help = run(sensvla_binary() + " weights inspect --help");
  EXPECT_EQ(sub_help.exit_code, 0);
  EXPECT_NE(sub_help.out.find("--checksum"), std::string::npos) << sub_help.out;
  auto version = run(sensvla_binary() + " --version");
  EXPECT_EQ(version.exit_code, 0);
  EXPECT_NE(version.out.find("sensvla 0."), std::string::npos) << version.out;
  EXPECT_EQ(run(sensvla_binary() + " weights inspect --no-such-flag x").exit_code, 2);
  EXPECT_EQ(run(sensvla_binary()).exit_code, 2) << "a subcommand is required";
}

}  // namespace sensvla
