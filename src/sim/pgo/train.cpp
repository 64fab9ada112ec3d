// The training run behind the simulator's profile-guided build
// (src/sim/pgo/CMakeLists.txt): a few simulated seconds of each scenario
// through the instrumented library, so that GCC learns which branches and
// calls are hot, and one `inspect --frame` render of the loading one.
// Seed 7, not the benchmark's seed 1.
//
// Usage: sensvla_sim_pgo_train OUT_DIR   (writes and removes two recordings)
#include <cstdio>
#include <filesystem>
#include <string>

#include "sim/frame_render.h"
#include "sim/simulator.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
    return 2;
  }
  const std::filesystem::path dir = argv[1];
  std::filesystem::create_directories(dir);
  for (const char* scenario : {"loading", "driving"}) {
    sensvla::sim::SimOptions options;
    options.scenario = scenario;
    options.duration_s = 6;
    options.seed = 7;
    const std::string path = (dir / (std::string(scenario) + ".mcap")).string();
    sensvla::sim::simulate_sequence(options, 0, path);
    if (std::string(scenario) == "loading") sensvla::sim::render_frame(path, 3.0);
    std::filesystem::remove(path);
  }
  return 0;
}
