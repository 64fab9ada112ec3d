// `sensvla compare` on metrics.json files computed from synthetic records:
// both tables with the relative change, --json, and bad input (exit 2,
// naming the file).
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "eval/metrics.h"
#include "test_util.h"

namespace sensvla::eval {
namespace {

using sensvla::testing::run;
using sensvla::testing::sensvla_binary;
using sensvla::testing::TempDir;

void write_metrics(const std::string& dir, const std::string& model, double scale) {
  ComponentStats s;
  for (int i = 0; i < kActionDim; ++i) s.names.push_back(kActionNames[i]);
  s.mean = {0, 0, 0, 0, 0, 0};
  s.std = s.min = s.max = s.q01 = s.q99 = {1, 1, 1, 1, 1, 1};
  s.count = 1;
  std::vector<PredictionRecord> records;
  for (const char* ablation : {"full", "no-cam"}) {
    for (const char* group : {"loading", "driving"}) {
      PredictionRecord r{std::string(group) + "-1", "seq", group, ablation, 0, {}, {}};
      for (int k = 0; k < kChunk; ++k) r.predicted[k][0] = scale * (std::string(ablation) == "full" ? 1.0 : 3.0);
      records.push_back(r);
    }
  }
  auto j = metrics_to_json(compute_metrics(records, s));
  j["model"] = model;
  std::filesystem::create_directories(dir);
  sensvla::testing::write_bytes(dir + "/metrics.json", j.dump());
}

TEST(CompareCli, TablesSideBySide) {
  TempDir tmp;
  write_metrics(tmp.path() + "/base", "baseline", 1.0);
  write_metrics(tmp.path() + "/ours", "sensvla", 0.5);
  auto r = run(sensvla_binary() + " compare " + tmp.path() + "/base " + tmp.path() + "/ours");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("| loading | Δ vs baseline | -50.0 % |"), std::string::npos) << r.out;
  // Baseline no-cam: vx off by 3, std 1, other components exact: Agg = 3 / 6, Δ× = 3.
  EXPECT_NE(r.out.find("| no-cam | 0.500 | 3.00 |"), std::string::npos) << r.out;
  auto j = run(sensvla_binary() + " compare --json " + tmp.path() + "/base " + tmp.path() + "/ours");
  ASSERT_EQ(j.exit_code, 0) << j.err;
  auto doc = nlohmann::json::parse(j.out);
  EXPECT_EQ(doc["reference"], "baseline");
  EXPECT_TRUE(doc["models"].contains("sensvla"));
}

TEST(CompareCli, BadInputExitsTwoNamingTheFile) {
  TempDir tmp;
  std::filesystem::create_directories(tmp.path() + "/broken");
  sensvla::testing::write_bytes(tmp.path() + "/broken/metrics.json", "{\"ablations\": ");
  auto r = run(sensvla_binary() + " compare " + tmp.path() + "/broken");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("broken/metrics.json: not valid JSON"), std::string::npos) << r.err;
  r = run(sensvla_binary() + " compare " + tmp.path() + "/missing");
  EXPECT_EQ(r.exit_code, 2);
  sensvla::testing::write_bytes(tmp.path() + "/broken/metrics.json", "{\"ablations\": {\"full\": {}}}");
  r = run(sensvla_binary() + " compare " + tmp.path() + "/broken");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("missing key 'ablations.full.agg_z'"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace sensvla::eval
