// Subcommand registry of the `deeplsd` executable.
//
// Each subcommand lives in its own file apps/cli/cmd_<name>.cpp and registers itself with a
// static `dlsd::cli::Register` object: `setup` adds the options to the CLI11 subcommand and
// returns the function that runs it. main() is the only place that catches dlsd::Error and
// turns it into a message and an exit code (0 ok, 1 usage, 2 bad input, 3 device).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace dlsd::cli {

using Runner = std::function<int()>;
using Setup = std::function<Runner(CLI::App&)>;

struct CommandInfo {
  std::string name;
  std::string help;
  Setup setup;
};

std::vector<CommandInfo>& registry();

struct Register {
  Register(std::string name, std::string help, Setup setup) {
    registry().push_back({std::move(name), std::move(help), std::move(setup)});
  }
};

}  // namespace dlsd::cli
