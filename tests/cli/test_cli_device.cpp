// Every command that takes --device refuses a malformed or unavailable
// device the same way, before doing any work: one line on stderr naming the
// option and the value, nothing on stdout, exit status 2.
#include <gtest/gtest.h>

#include <torch/cuda.h>

#include <algorithm>
#include <string>
#include <vector>

#include "test_util.h"

namespace sensvla {
namespace {

using testing::run;
using testing::sensvla_binary;
using testing::TempDir;

// The commands, with the other arguments they require (never reached: the
// device is checked first, so the paths need not exist).
std::vector<std::string> device_commands(const TempDir& dir) {
  const std::string missing = dir.file("missing");
  return {
      "bench policy --config tiny",
      "bench pillars --points 1000",
      "train --config configs/tiny.toml --data " + missing + " --out " + missing,
      "eval --checkpoint " + missing + " --data " + missing + " --out " + missing,
      "viz --checkpoint " + missing + " --data " + missing + " --sample 0 --out " + missing + ".png",
  };
}

void expect_refused(const std::string& command, const std::string& device) {
  auto r = run(sensvla_binary() + " " + command + " --device " + device);
  EXPECT_EQ(r.exit_code, 2) << command << " --device " << device << "\n" << r.err;
  EXPECT_TRUE(r.out.empty()) << command << ": " << r.out;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << command << ":\n" << r.err;
  EXPECT_NE(r.err.find("--device '" + device + "'"), std::string::npos) << command << ": " << r.err;
}

}  // namespace

TEST(CliDevice, MalformedDeviceIsOneLineExit2) {
  TempDir dir;
  for (const auto& command : device_commands(dir))
    for (const char* device : {"gpu", "cuda:x", "cuda:"}) expect_refused(command, device);
}

TEST(CliDevice, UnavailableCudaIsOneLineExit2) {
  if (torch::cuda::is_available()) GTEST_SKIP() << "a CUDA device is present";
  TempDir dir;
  for (const auto& command : device_commands(dir))
    for (const char* device : {"cuda", "cuda:1"}) expect_refused(command, device);
}

}  // namespace sensvla
