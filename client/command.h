#pragma once
// Each client subcommand lives in its own file and registers itself here, so adding a
// command touches one file.
#include <functional>
#include <vector>

#include <CLI/CLI.hpp>

namespace pileflow::client {

// Adds a subcommand to the app; the callback it sets runs the command and reports its
// exit status through exit_code.
using CommandFactory = std::function<void(CLI::App& app, int& exit_code)>;

std::vector<CommandFactory>& command_registry();

struct RegisterCommand {
  explicit RegisterCommand(CommandFactory factory) { command_registry().push_back(std::move(factory)); }
};

}  // namespace pileflow::client
