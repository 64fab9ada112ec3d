// A tiny random checkpoint served live: `sensvla serve --checkpoint DIR` +
// `sensvla bridge --simulate` over the loopback wire (domain 152). The
// model source builds each observation from the node's live recording on
// the inference thread and the chunks reach the controller.
//
// Deadline rule: with the machine idle (1-minute load average below 1.0
// when the run starts and ends) the run must have no deadline miss; on a
// loaded machine the count is printed, not asserted.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "dds/dds_test_util.h"
#include "policy/checkpoint.h"
#include "policy/model.h"
#include "policy/policy_test_util.h"
#include "test_util.h"

namespace sensvla::loop {
namespace {

namespace pt = policy::testing;
using dds::testing::Background;
using sensvla::testing::sensvla_binary;

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

double load_average() {
  double l = 99;
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf", &l) != 1) l = 99;
    std::fclose(f);
  }
  return l;
}

TEST(ServeModel, TinyCheckpointServesLive) {
  sensvla::testing::TempDir tmp;
  auto config = pt::tiny_config(pt::write_tiny_vlm(tmp.path()));
  auto bev = pt::write_tiny_bev(tmp.path(), config);
  torch::manual_seed(5);
  auto model = policy::build_policy_model(config, policy::ModelKind::SensVLA, torch::kCPU, "", bev);
  policy::save_policy_checkpoint(model, pt::tiny_stats(), tmp.path() + "/sensvla");

  const int domain = dds::testing::domains::kServeModel;
  const double load_before = load_average();
  Background serve(sensvla_binary() + " serve --checkpoint " + tmp.path() + "/sensvla --domain " +
                       std::to_string(domain) + " --transport loopback --json --duration 60",
                   tmp.file("serve.out"), tmp.file("serve.err"));
  Background bridge(sensvla_binary() + " bridge --simulate --scenario loading --seed 11 --duration 15 --domain " +
                        std::to_string(domain) + " --transport loopback --wait-for-node 40 --json",
                    tmp.file("bridge.out"), tmp.file("bridge.err"));
  ASSERT_EQ(bridge.wait(120), 0) << slurp(tmp.file("bridge.err"));
  serve.signal(SIGTERM);
  ASSERT_EQ(serve.wait(30), 0) << slurp(tmp.file("serve.err"));
  const double load_after = load_average();

  const auto b = nlohmann::json::parse(slurp(tmp.file("bridge.out")));
  EXPECT_TRUE(b["node_found"].get<bool>());
  EXPECT_EQ(b["collisions"].get<int>(), 0);
  const auto s = nlohmann::json::parse(slurp(tmp.file("serve.out")));
  EXPECT_GT(s["chunks"].get<int>(), 25) << s.dump(2);  // > 1 chunk/s of a 15 s session
  EXPECT_EQ(s["malformed"].get<int>(), 0);
  const int64_t misses = s["deadline_misses"].get<int64_t>();
  std::printf("tiny checkpoint live: %d chunks, compute p50 %.1f ms p99 %.1f ms (prepare p50 %.2f ms), "
              "%lld deadline misses, %lld late ticks, load %.2f -> %.2f\n",
              s["chunks"].get<int>(), s["compute_ms"]["p50"].get<double>(), s["compute_ms"]["p99"].get<double>(),
              s["prepare_ms"]["p50"].get<double>(), static_cast<long long>(misses),
              s["late_ticks"].get<long long>(), load_before, load_after);
  if (load_before < 1.0 && load_after < 1.0) {
    EXPECT_EQ(misses, 0);
  }
}

}  // namespace
}  // namespace sensvla::loop
