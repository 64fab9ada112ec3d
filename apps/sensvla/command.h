// Subcommand registry of the `sensvla` binary. Each cmd_*.cpp registers its
// subcommand with a static SENSVLA_COMMAND(...) so adding a command touches
// only its own file. Commands are thin layers over the libraries: parse
// flags, call the library, print a human summary or (with --json) exactly one
// JSON document on stdout. Errors propagate as sensvla::Error; main() turns
// them into a one-line message and exit status 2 (bad input) or 1.
#pragma once

#include <functional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace sensvla::cli {

using CommandSetup = std::function<void(CLI::App& root)>;

struct CommandEntry {
  std::string name;  // sort key for --help
  CommandSetup setup;
};

std::vector<CommandEntry>& command_registry();
// `sensvla bench <name>` subcommands; setup receives the `bench` App.
std::vector<CommandEntry>& bench_registry();

struct RegisterCommand {
  RegisterCommand(std::string name, CommandSetup setup) {
    command_registry().push_back({std::move(name), std::move(setup)});
  }
};

struct RegisterBench {
  RegisterBench(std::string name, CommandSetup setup) {
    bench_registry().push_back({std::move(name), std::move(setup)});
  }
};

}  // namespace sensvla::cli

#define SENSVLA_CONCAT_INNER(a, b) a##b
#define SENSVLA_CONCAT(a, b) SENSVLA_CONCAT_INNER(a, b)
#define SENSVLA_COMMAND(name, setup) \
  static ::sensvla::cli::RegisterCommand SENSVLA_CONCAT(sensvla_command_, __LINE__)(name, setup)
// Registers `sensvla bench <name>`; `setup` adds its subcommand to the bench App.
#define SENSVLA_BENCH_COMMAND(name, setup) \
  static ::sensvla::cli::RegisterBench SENSVLA_CONCAT(sensvla_bench_, __LINE__)(name, setup)
