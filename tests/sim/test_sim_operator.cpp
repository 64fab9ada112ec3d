// The expert operator closes the loop in seeded scenes: it completes
// loading V-cycles (material leaves the pile and lands in the dump target)
// and drives a tunnel to its exit, never touching an obstacle or a wall.
#include <gtest/gtest.h>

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
