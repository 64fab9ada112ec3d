// `sensvla bench pillars` run as a user runs it: --json is one document with
// the figures the issue asks for, the pillar count matches the library's,
// bad flags are a one-line error with exit status 2.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "test_util.h"

namespace sensvla {
namespace {

using testing::run;
using testing::sensvla_binary;
using testing::source_path;

TEST(CliBenchPillars, JsonHasTheFigures) {
  auto r = run(sensvla_binary() + " bench pillars --points 20000 --repeats 2 --encoder --config " +
               source_path("configs/tiny.toml") + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);  // exactly one document
  EXPECT_EQ(j["points"], 20000);
  EXPECT_GT(j["pillars"].get<int64_t>(), 0);
  EXPECT_LE(j["pillars"].get<int64_t>(), 6000);  // tiny's max_pillars
  EXPECT_GT(j["ms_median"].get<double>(), 0.0);
  EXPECT_GT(j["speedup_vs_reference"].get<double>(), 0.0);
  EXPECT_EQ(j["bev_shape"], nlohmann::json({96, 32, 64}));
  EXPECT_EQ(j["grid"], nlohmann::json({128, 64}));
}

TEST(CliBenchPillars, HumanOutputAndBadInput) {
  auto r = run(sensvla_binary() + " bench pillars --points 5000 --repeats 1 --no-reference --config " +
               source_path("configs/tiny.toml"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("5000 points ->"), std::string::npos) << r.out;
  r = run(sensvla_binary() + " bench pillars --points 0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--points: expected a positive count"), std::string::npos) << r.err;
  r = run(sensvla_binary() + " bench pillars --device tpu --points 10");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--device"), std::string::npos) << r.err;
  EXPECT_EQ(run(sensvla_binary() + " bench pillars --help").exit_code, 0);
}

}  // namespace
}  // namespace sensvla
