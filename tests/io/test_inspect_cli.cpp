// `sensvla inspect` as a user runs it: JSON fields, rates and gaps, the
// sensvla metadata record, problems of a damaged file, and exit status 2 with
// a one-line error for a file that is not MCAP.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "io/mcap_writer.h"
#include "io_test_util.h"
#include "test_util.h"

namespace sensvla::io {
namespace {

using sensvla::testing::run;
using sensvla::testing::sensvla_binary;
using sensvla::testing::TempDir;

// 4 s of /vehicle/command at 25 Hz with one tick missing, and IMU at 100 Hz.
std::string write_sample(const TempDir& dir) {
  const std::string path = dir.file("rec.mcap");
  WriterOptions o;
  o.chunk_size = 16 << 10;  // several chunks, so a cut file keeps the complete ones
  McapWriter w(path, o);
  uint16_t cmd = add_ros2_channel<msg::LoaderCommand>(w, "/vehicle/command");
  uint16_t imu = add_ros2_channel<msg::Imu>(w, "/sensors/imu_cab");
  testing::RandomMessages r(5);
  const uint64_t t0 = 2'000'000'000ull;
  for (int i = 0; i < 400; ++i) {
    const uint64_t t = t0 + i * 10'000'000ull;
    if (i % 4 == 0 && i != 200) {
      auto m = encode(r.command());
      w.write_message(cmd, t, t, m.data(), m.size());
    }
    auto m = encode(r.imu());
    w.write_message(imu, t, t, m.data(), m.size());
  }
  w.write_metadata({"sensvla", {{"scenario", "loading"}, {"seed", "3"}, {"simulator", "0.1.0"}}});
  w.close();
  return path;
}

TEST(InspectCli, JsonListsTopicsRatesGapsAndMetadata) {
  TempDir dir;
  const std::string path = write_sample(dir);
  auto res = run(sensvla_binary() + " inspect --json " + path);
  ASSERT_EQ(res.exit_code, 0) << res.err;
  auto j = nlohmann::json::parse(res.out);
  EXPECT_EQ(j["profile"], "ros2");
  EXPECT_EQ(j["start_ns"], 2'000'000'000ull);
  EXPECT_EQ(j["end_ns"], 2'000'000'000ull + 399 * 10'000'000ull);
  EXPECT_EQ(j["message_count"], 400 + 99);
  ASSERT_EQ(j["topics"].size(), 2u);
  const auto& imu = j["topics"][0];
  EXPECT_EQ(imu["topic"], "/sensors/imu_cab");
  EXPECT_EQ(imu["schema"], "sensor_msgs/msg/Imu");
  EXPECT_EQ(imu["message_count"], 400);
  EXPECT_NEAR(imu["rate_hz"].get<double>(), 100.0, 1e-9);
  EXPECT_EQ(imu["max_gap_ns"], 10'000'000);
  const auto& cmd = j["topics"][1];
  EXPECT_EQ(cmd["topic"], "/vehicle/command");
  EXPECT_EQ(cmd["schema"], "sensvla_msgs/msg/LoaderCommand");
  EXPECT_EQ(cmd["message_count"], 99);
  EXPECT_EQ(cmd["max_gap_ns"], 80'000'000);  // the missing tick
  EXPECT_NEAR(cmd["rate_hz"].get<double>(), 98.0 / 3.96, 1e-9);
  EXPECT_EQ(j["metadata"]["sensvla"]["scenario"], "loading");
  EXPECT_EQ(j["problems"].size(), 0u);

  auto human = run(sensvla_binary() + " inspect " + path);
  EXPECT_EQ(human.exit_code, 0);
  EXPECT_NE(human.out.find("/vehicle/command"), std::string::npos);
  EXPECT_NE(human.out.find("scenario=loading"), std::string::npos);
}

TEST(InspectCli, TruncatedFileListsProblemsAndKeepsMessages) {
  TempDir dir;
  const std::string path = write_sample(dir);
  std::string bytes = sensvla::testing::read_bytes(path);
  const std::string cut = dir.file("cut.mcap");
  sensvla::testing::write_bytes(cut, bytes.substr(0, bytes.size() * 2 / 3));
  auto res = run(sensvla_binary() + " inspect --json --decode " + cut);
  ASSERT_EQ(res.exit_code, 0) << res.err;
  auto j = nlohmann::json::parse(res.out);
  EXPECT_GT(j["message_count"].get<int>(), 100);
  ASSERT_GE(j["problems"].size(), 1u);
  EXPECT_TRUE(j["problems"][0].contains("offset"));
}

TEST(InspectCli, NotMcapIsAOneLineErrorWithStatus2) {
  TempDir dir;
  const std::string path = dir.file("notes.mcap");
  sensvla::testing::write_bytes(path, "this is not a recording\n");
  auto res = run(sensvla_binary() + " inspect " + path);
  EXPECT_EQ(res.exit_code, 2);
  EXPECT_TRUE(res.out.empty());
  EXPECT_NE(res.err.find("not an MCAP file"), std::string::npos) << res.err;
  EXPECT_EQ(std::count(res.err.begin(), res.err.end(), '\n'), 1) << res.err;
  auto missing = run(sensvla_binary() + " inspect " + dir.file("absent.mcap"));
  EXPECT_EQ(missing.exit_code, 2);
  auto help = run(sensvla_binary() + " inspect --help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("--json"), std::string::npos);
}

}  // namespace
}  // namespace sensvla::io
