// The expert operator closes the loop in seeded scenes: it completes
// loading V-cycles (material leaves the pile and lands in the dump target)
// and drives a tunnel to its exit, never touching an obstacle or a wall.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "sim/operator.h"
#include "sim/scene.h"
#include "sim_test_util.h"

namespace sensvla::sim {
namespace {

double pile_volume(const World& w) {
  double v = 0;
  const Heightfield& p = w.pile;
  for (int j = 0; j < p.ny(); ++j)
    for (int i = 0; i < p.nx(); ++i)
      v += std::max(0.0, p.at(i, j) - w.ground_height(p.x0() + i * p.cell(), p.y0() + j * p.cell()));
  return v * p.cell() * p.cell();
}

TEST(SimOperator, CompletesLoadingCyclesWithoutCollision) {
  for (uint64_t seed : {1, 2, 3}) {
    Rng rng(seed, 0, "scene");
    Scene scene = make_loading_scene(rng);
    const double before = pile_volume(scene.world);
    auto r = testing::run_operator(scene, seed, 150, [](const Operator& op, const Machine&) { return op.cycles() >= 2; });
    EXPECT_GE(r.cycles, 2) << "seed " << seed << " after " << r.seconds << " s";
    EXPECT_FALSE(r.collision) << "seed " << seed << " at " << r.collision_time << " s";
    EXPECT_GT(r.dumped_on_target, 2.0) << "seed " << seed;  // m^3 into the hopper/truck
    const double removed = before - pile_volume(scene.world);
    EXPECT_GT(removed, 2.0) << "seed " << seed;            // the pile changed
    EXPECT_NEAR(removed, r.dumped_on_target, 0.05 * removed + 0.3) << "seed " << seed;
  }
}

// `sensvla simulate --jobs N` runs operators on several threads at once: the
// task prompt of each must name its own site's dump target, however the
// threads interleave (the prompt table was once rebuilt in shared storage on
// every call, and a sequence could record the other site's "truck"/"hopper").
TEST(SimOperator, PromptsAreThreadSafe) {
  std::vector<Scene> scenes;
  for (uint64_t seed = 1; scenes.size() < 2 && seed < 64; ++seed) {
    Rng rng(seed, 0, "scene");
    Scene s = make_loading_scene(rng);
    if (scenes.empty() || s.world.dump_name != scenes[0].world.dump_name) scenes.push_back(std::move(s));
  }
  ASSERT_EQ(scenes.size(), 2u);
  std::vector<Operator> ops;
  for (size_t i = 0; i < scenes.size(); ++i) {
    Rng rng(7, i, "operator");
    ops.emplace_back(scenes[i], OperatorStyle::draw(rng), rng);
  }
  std::atomic<int> wrong{0};
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      const Operator& op = ops[t % 2];
      const std::string& mine = scenes[t % 2].world.dump_name;
      const std::string& other = scenes[1 - t % 2].world.dump_name;
      for (int k = 0; k < 20000; ++k) {
        const std::string p = op.prompt();
        if (p.find(mine) == std::string::npos || p.find(other) != std::string::npos) ++wrong;
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(wrong.load(), 0);
}

TEST(SimOperator, TraversesTunnelWithoutCollision) {
  for (uint64_t seed : {1, 2, 3}) {
    Rng rng(seed, 0, "scene");
    Scene scene = make_tunnel_scene(rng, 40);
    auto r = testing::run_operator(scene, seed, 200, [](const Operator& op, const Machine&) { return op.finished(); });
    EXPECT_TRUE(r.finished) << "seed " << seed << " progress " << r.progress << " of " << scene.world.tunnel.length();
    EXPECT_FALSE(r.collision) << "seed " << seed << " at " << r.collision_time << " s";
    EXPECT_GT(r.progress, scene.world.tunnel.length() - 12);
  }
}

}  // namespace
}  // namespace sensvla::sim
