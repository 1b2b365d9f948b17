// pileflow: the command-line client. Subcommands register themselves (command.h).
#include <exception>
#include <iostream>

#include "client/cmd_common.h"
#include "client/command.h"
#include "core/util/build_info.h"

namespace pileflow::client {
std::vector<CommandFactory>& command_registry() {
  static std::vector<CommandFactory> registry;
  return registry;
}
}  // namespace pileflow::client

int main(int argc, char** argv) {
  CLI::App app{"pileflow: vibrated granular piles, simulated and measured"};
  app.set_version_flag("--version", [] { return pileflow::util::version_text("pileflow"); },
                       "the version, source revision, compiler and flags of this build");
  app.require_subcommand(1);
  int exit_code = 0;
  for (auto& factory : pileflow::client::command_registry()) factory(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every other parse error is bad input (cmd_common.h).
    return app.exit(e) == 0 ? pileflow::client::kExitOk : pileflow::client::kExitBadInput;
  } catch (const std::exception& e) {
    return pileflow::client::report_error("", e);
  }
  return exit_code;
}
