// `sensvla simulate` and `sensvla inspect --frame/--png` as a user runs
// them: help, one JSON document with --json, files on disk, exit status 2
// with a one-line message for bad input.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "io/image_codec.h"
#include "test_util.h"

namespace sensvla::sim {
namespace {

using nlohmann::json;
using sensvla::testing::read_bytes;
using sensvla::testing::run;
using sensvla::testing::sensvla_binary;
using sensvla::testing::TempDir;

TEST(SimCli, Help) {
  auto r = run(sensvla_binary() + " simulate --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* flag : {"--out", "--sequences", "--seed", "--preset", "--scenario", "--duration", "--jobs", "--json"})
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
  r = run(sensvla_binary() + " inspect --help");
  EXPECT_NE(r.out.find("--frame"), std::string::npos);
  EXPECT_NE(r.out.find("--png"), std::string::npos);
}

TEST(SimCli, SimulateThenInspectAFrame) {
  TempDir dir;
  auto r = run(sensvla_binary() + " simulate --out " + dir.file("ds") +
               " --sequences 2 --seed 3 --duration 2 --jobs 2 --scenario mixed --json --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json doc = json::parse(r.out);
  ASSERT_EQ(doc["files"].size(), 2u);
  const std::string file = doc["files"][0]["path"];
  EXPECT_TRUE(std::filesystem::exists(file));
  EXPECT_EQ(std::filesystem::file_size(file), doc["files"][0]["bytes"].get<uint64_t>());

  // The plain inspect report still works on a simulated file.
  r = run(sensvla_binary() + " inspect " + file + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json report = json::parse(r.out);
  EXPECT_EQ(report["metadata"]["sensvla"]["seed"], "3");
  EXPECT_TRUE(report["problems"].empty());

  r = run(sensvla_binary() + " inspect " + file + " --frame 1.5 --png " + dir.file("f.png") + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const json f = json::parse(r.out);
  EXPECT_GE(f["lidar_sweeps"].get<int>(), 8);  // 0.5 s of two 10 Hz lidars
  EXPECT_GT(f["front_camera_stamp_ns"].get<uint64_t>(), 0u);
  const std::string png = read_bytes(dir.file("f.png"));
  io::RgbImage img = io::decode_png(reinterpret_cast<const uint8_t*>(png.data()), png.size(), "f.png");
  EXPECT_EQ(img.width, f["width"].get<int>());
  EXPECT_EQ(img.height, f["height"].get<int>());
}

TEST(SimCli, BadInputIsExitTwoWithOneLine) {
  TempDir dir;
  auto r = run(sensvla_binary() + " simulate --out " + dir.file("x") + " --preset fast --quiet");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--preset"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  r = run(sensvla_binary() + " simulate --out " + dir.file("x") + " --scenario quarry --quiet");
  EXPECT_EQ(r.exit_code, 2);
  r = run(sensvla_binary() + " simulate --out " + dir.file("y") + " --duration 1 --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string file = dir.file("y") + "/seq_00000_" +
                           (std::filesystem::exists(dir.file("y") + "/seq_00000_loading.mcap") ? "loading" : "driving") +
                           ".mcap";
  r = run(sensvla_binary() + " inspect " + file + " --frame 30 --png " + dir.file("z.png"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("outside the recording"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("z.png")));
  r = run(sensvla_binary() + " inspect " + file + " --frame 0.5");  // --png missing
  EXPECT_EQ(r.exit_code, 2);
}

}  // namespace
}  // namespace sensvla::sim
