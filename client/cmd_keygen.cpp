// pileflow keygen: a CURVE key pair for a user or for the server.
#include <filesystem>
#include <iostream>
#include <memory>

#include "client/cmd_common.h"
#include "client/command.h"
#include "proto/keys.h"

namespace pileflow::client {
namespace {

struct KeygenOptions {
  std::string prefix;
  bool json = false;
  bool overwrite = false;
};

void register_keygen(CLI::App& app, int& exit_code) {
  auto options = std::make_shared<KeygenOptions>();
  auto* command = app.add_subcommand("keygen", "write a CURVE key pair as PREFIX.public and PREFIX.secret (Z85)");
  command->add_option("--out", options->prefix, "file name prefix")->required();
  command->add_flag("--force", options->overwrite, "replace existing key files");
  command->add_flag("--json", options->json, "print JSON");
  command->callback([options, &exit_code] {
    run_guarded(exit_code, [&] {
      const std::string secret = options->prefix + ".secret";
      if (std::filesystem::exists(secret) && !options->overwrite) {
        throw std::invalid_argument(secret + " exists; --force replaces it (and locks out the old key)");
      }
      const auto keys = protocol::generate_key_pair();
      protocol::write_key_pair(options->prefix, keys);
      if (options->json) {
        std::cout << nlohmann::json{{"public", options->prefix + ".public"}, {"secret", secret},
                                    {"public_key", keys.public_key}}
                         .dump()
                  << "\n";
      } else {
        std::cout << "wrote " << options->prefix << ".public and " << secret << " (mode 0600)\n"
                  << "users file line: NAME " << keys.public_key << "\n";
      }
      return kExitOk;
    });
  });
}

const RegisterCommand keygen_command(register_keygen);

}  // namespace
}  // namespace pileflow::client
