// pileflowd: the pileflow job daemon (see docs/service.md).
#include <csignal>
#include <iostream>

#include <CLI/CLI.hpp>

#include "core/util/build_info.h"
#include "server/daemon.h"
#include "server/protocol.h"

namespace {

std::atomic<bool> stop_requested{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");

extern "C" void request_stop(int) { stop_requested = true; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pileflowd: queues and runs pileflow jobs, stores their results in SQLite"};
  app.set_version_flag("--version", [] { return pileflow::util::version_text("pileflowd"); },
                       "the version, source revision, compiler and flags of this build");
  pileflow::server::DaemonConfig config;
  config.database = std::string(pileflow::protocol::kDefaultDatabase);
  config.endpoint = std::string(pileflow::protocol::kDefaultEndpoint);
  std::string database = config.database.string(), users_file, server_key;
  app.add_option("--db", database, "SQLite store")->capture_default_str();
  app.add_option("--endpoint", config.endpoint, "ZeroMQ endpoint to bind")->capture_default_str();
  app.add_option("--workers", config.workers, "jobs run at once")->capture_default_str();
  app.add_option("--threads-per-job", config.threads_per_job, "threads of each job (same result)")
      ->capture_default_str();
  app.add_option("--users", users_file, "users file (name public-key [admin]); requires CURVE keys");
  app.add_option("--server-key", server_key, "the server's key pair PREFIX (PREFIX.public, PREFIX.secret)");
  CLI11_PARSE(app, argc, argv);
  try {
    config.database = database;
    if (!users_file.empty()) config.users = pileflow::server::Users::load(users_file);
    if (!server_key.empty()) config.server_keys = pileflow::server::read_key_pair(server_key);
    struct sigaction action {};
    action.sa_handler = request_stop;
    sigemptyset(&action.sa_mask);
    sigaction(SIGTERM, &action, nullptr);
    sigaction(SIGINT, &action, nullptr);
    pileflow::server::serve(config, stop_requested);
  } catch (const std::exception& e) {
    std::cerr << "pileflowd: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
