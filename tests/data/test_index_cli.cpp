// `sensvla index` as a user runs it: the JSON document's keys and counts,
// statistics written with --stats-out and loadable, the human summary, and
// one-line errors with exit status 2 for bad input, a report line for an
// unreadable recording.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/norm_stats.h"
#include "data_test_util.h"
#include "test_util.h"

namespace sensvla::data {
namespace {

class IndexCli : public ::testing::Test {
 protected:
  void SetUp() override {
    for (int i = 0; i < 5; ++i) {
      testing::Fixture f;
      f.duration_s = 4.4;  // 110 ticks, 10 kept
      f.scenario = i == 4 ? "driving" : "loading";
      testing::write_fixture(dir_.file("seq_" + std::to_string(i) + ".mcap"), f);
    }
  }
  testing::TempDir dir_;
};

TEST_F(IndexCli, JsonReportAndStatistics) {
  const auto r = testing::run(testing::sensvla_binary() + " index --data " + dir_.path() + " --json --stats-out " +
                              dir_.file("stats.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);  // exactly one document
  EXPECT_EQ(j["sequences"], 5);
  EXPECT_EQ(j["samples"]["train"].get<int>() + j["samples"]["val"].get<int>() + j["samples"]["test"].get<int>(), 50);
  EXPECT_EQ(j["samples"]["val"], 10);
  EXPECT_EQ(j["samples"]["test"], 10);
  EXPECT_EQ(j["sequences_by_split"], (nlohmann::json{{"train", 3}, {"val", 1}, {"test", 1}}));
  EXPECT_EQ(j["discarded"]["sequence_edge"], 5 * 100);
  for (const char* reason : {"calibration", "time_backwards", "command_missing", "camera", "lidar", "sensor_gap"})
    EXPECT_EQ(j["discarded"][reason], 0) << reason;
  EXPECT_TRUE(j["by_task_group"].contains("loading"));
  EXPECT_EQ(j["norm_stats"]["state"]["count"], j["samples"]["train"]);
  const NormStats stats = load_norm_stats(dir_.file("stats.json"));
  EXPECT_EQ(stats.action.count, j["samples"]["train"].get<int64_t>() * 10);
  // Second run: everything from the cache, same answer.
  const auto again = testing::run(testing::sensvla_binary() + " index --data " + dir_.path() + " --json");
  const auto k = nlohmann::json::parse(again.out);
  EXPECT_EQ(k["cache"]["hits"], 5);
  EXPECT_EQ(k["samples"], j["samples"]);
  EXPECT_EQ(k["discarded"], j["discarded"]);
}

TEST_F(IndexCli, HumanSummaryAndHelp) {
  const auto r = testing::run(testing::sensvla_binary() + " index --data " + dir_.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("5 sequences"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sequence_edge 500"), std::string::npos) << r.out;
  const auto h = testing::run(testing::sensvla_binary() + " index --help");
  EXPECT_EQ(h.exit_code, 0);
  EXPECT_NE(h.out.find("--data"), std::string::npos);
}

TEST_F(IndexCli, BadInputIsOneLineExitTwo) {
  const auto r = testing::run(testing::sensvla_binary() + " index --data " + dir_.file("missing"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not a directory"), std::string::npos) << r.err;
  testing::write_bytes(dir_.file("split.json"), R"({"train": ["seq_0"], "val": []})");
  const auto s = testing::run(testing::sensvla_binary() + " index --data " + dir_.path() + " --split " + dir_.file("split.json"));
  EXPECT_EQ(s.exit_code, 2);
  EXPECT_NE(s.err.find("'seq_1' is in none of"), std::string::npos) << s.err;
  testing::write_bytes(dir_.file("broken.mcap"), "not an mcap file at all");
  // A file that is not MCAP at all is a report line, not the end of the dataset.
  const auto b = testing::run(testing::sensvla_binary() + " index --data " + dir_.path() + " --no-cache --json");
  EXPECT_EQ(b.exit_code, 0) << b.err;
  const auto j = nlohmann::json::parse(b.out);
  EXPECT_EQ(j["sequences"], 6);
  ASSERT_EQ(j["problems"].size(), 1u);
  EXPECT_NE(j["problems"][0].get<std::string>().find("broken.mcap"), std::string::npos);
}

}  // namespace
}  // namespace sensvla::data
