// `sensvla bench <name>`: the benchmarks a user runs on their own machine
// (pillars, policy, ...). Each benchmark registers itself from its own
// cmd_*.cpp with SENSVLA_BENCH_COMMAND, so this file only builds the parent.
#include <algorithm>

#include <CLI/CLI.hpp>

#include "command.h"

namespace sensvla::cli {

std::vector<CommandEntry>& bench_registry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

namespace {

void setup_bench(CLI::App& root) {
  auto* bench = root.add_subcommand("bench", "Run a benchmark and print its figures (--json for one JSON document)");
  bench->require_subcommand(1);
  auto& registry = bench_registry();
  std::sort(registry.begin(), registry.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  for (const auto& entry : registry) entry.setup(*bench);
}

SENSVLA_COMMAND("bench", setup_bench);

}  // namespace
}  // namespace sensvla::cli
