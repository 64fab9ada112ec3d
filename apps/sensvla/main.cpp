// Entry point of the `sensvla` binary: builds the CLI11 tree from the
// registered subcommands and maps failures to exit codes (SPEC §8):
// 0 ok, 2 bad input (including bad flags), 1 internal error.
#include <algorithm>
#include <cstdio>
#include <exception>

#include <CLI/CLI.hpp>

#include "command.h"
#include "core/error.h"
#include "core/log.h"
#include "core/torch_compat.h"

namespace sensvla::cli {

std::vector<CommandEntry>& command_registry() {
  static std::vector<CommandEntry> registry;
  return registry;
}

}  // namespace sensvla::cli

int main(int argc, char** argv) {
  using namespace sensvla;
  // LibTorch's own warnings (beta-API notices and the like) go to the debug
  // log, so a failing command still prints exactly one error line.
  compat::WarningRedirect torch_warnings([](const std::string& msg) { SENSVLA_LOG(Debug) << "torch: " << msg; });
  CLI::App app{"sensVLA: vision-language-action policy for an autonomous wheel loader"};
  app.set_version_flag("--version", std::string("sensvla ") + SENSVLA_VERSION);
  app.require_subcommand(1);
  std::string level;
  app.add_option("--log-level", level, "debug, info, warn, error or off (default: $SENSVLA_LOG_LEVEL or info)")
      ->each([](const std::string& name) { set_log_level(parse_log_level(name)); });

  auto& registry = cli::command_registry();
  std::sort(registry.begin(), registry.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  for (const auto& entry : registry) entry.setup(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  } catch (const Error& e) {
    std::fprintf(stderr, "sensvla: error: %s\n", e.what());
    return e.exit_code();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sensvla: internal error: %s\n", e.what());
    return 1;
  }
  return 0;
}
