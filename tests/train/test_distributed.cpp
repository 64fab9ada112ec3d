// Data-parallel collectives with two real Gloo ranks over a loopback
// TCPStore: two processes of dist_worker, each checking the results it must
// get; and the environment parser's errors.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <thread>

#include "core/build_paths.h"
#include "core/error.h"
#include "loopback_port.h"
#include "test_util.h"
#include "train/distributed.h"

namespace sensvla::train {
namespace {

using sensvla::testing::run;

using testing::free_port;

TEST(DataParallel, TwoGlooRanksAgree) {
  const std::string worker = std::string(sensvla::build_paths::binary_dir()) + "/tests/train/train_dist_worker";
  const int port = free_port();
  sensvla::testing::RunResult results[2];
  std::thread ranks[2];
  for (int r = 0; r < 2; ++r) {
    ranks[r] = std::thread([&, r] {
      results[r] = run("RANK=" + std::to_string(r) + " WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" +
                       std::to_string(port) + " OMP_NUM_THREADS=1 " + worker);
    });
  }
  for (auto& t : ranks) t.join();
  for (int r = 0; r < 2; ++r) {
    EXPECT_EQ(results[r].exit_code, 0) << "rank " << r << ": " << results[r].out << results[r].err;
    EXPECT_NE(results[r].out.find("rank " + std::to_string(r) + " of 2 ok (gloo)"), std::string::npos);
  }
}

TEST(DataParallel, EnvironmentErrorsNameTheVariable) {
  ::setenv("WORLD_SIZE", "2", 1);
  ::setenv("RANK", "2", 1);
  auto e = sensvla::testing::error_of([] { dist_env_from_environment(); });
  EXPECT_NE(e.find("RANK=2 must be below WORLD_SIZE=2"), std::string::npos) << e;
  ::setenv("RANK", "zero", 1);
  e = sensvla::testing::error_of([] { dist_env_from_environment(); });
  EXPECT_NE(e.find("RANK='zero'"), std::string::npos) << e;
  ::unsetenv("RANK");
  ::unsetenv("WORLD_SIZE");
  DistEnv one = dist_env_from_environment();
  EXPECT_FALSE(one.enabled());
  EXPECT_EQ(one.rank, 0);
}

}  // namespace
}  // namespace sensvla::train
