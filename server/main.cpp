// pileflowd: the pileflow job daemon (see docs/service.md).
#include <csignal>
#include <filesystem>
#include <sstream>
#include <iostream>

#include <CLI/CLI.hpp>

#include "core/util/build_info.h"
#include "server/daemon.h"
#include "proto/protocol.h"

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
  app.add_option("--workers", config.workers, "jobs run at once in this process (0: only remote workers run jobs)")->capture_default_str();
  app.add_option("--threads-per-job", config.threads_per_job, "threads of each job (same result)")
      ->capture_default_str();
  app.add_option("--request-nice", config.request_nice,
                 "how much lower than the jobs' the request loop's priority is (nice increment, 0-19)")
      ->capture_default_str();
  app.add_option("--users", users_file, "users file (name public-key [admin]); requires CURVE keys");
  app.add_option("--server-key", server_key, "the server's key pair PREFIX (PREFIX.public, PREFIX.secret)");
  // Remote workers and Slurm (docs/service.md).
  std::string slurm_extra, worker_key;
  app.add_option("--executor", config.executor, "where jobs run: local (threads here) or slurm (one sbatch per job)")
      ->capture_default_str()
      ->check(CLI::IsMember({"local", "slurm"}));
  app.add_option("--slurm-partition", config.slurm.partition, "Slurm partition (default: the cluster's)");
  app.add_option("--slurm-max-jobs", config.slurm.max_jobs, "Slurm jobs of this daemon at once")
      ->capture_default_str();
  app.add_option("--slurm-extra", slurm_extra, "more sbatch options, separated by spaces (e.g. \"--time=2:00:00 --qos=long\")");
  app.add_option("--slurm-worker", config.slurm.worker_command,
                 "the pileflow binary as the nodes see it (default: the one beside pileflowd)");
  app.add_option("--worker-endpoint", config.slurm.worker_endpoint,
                 "the endpoint Slurm workers connect to (default: the bound one)");
  app.add_option("--worker-key", worker_key, "the key pair PREFIX Slurm workers use under CURVE (a worker-role key)");
  app.add_option("--worker-timeout", config.worker_timeout_s, "seconds without a heartbeat before a worker is given up")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    config.database = database;
    if (!users_file.empty()) config.users = pileflow::protocol::Users::load(users_file);
    if (!server_key.empty()) config.server_keys = pileflow::protocol::read_key_pair(server_key);
    std::istringstream extra(slurm_extra);
    for (std::string word; extra >> word;) config.slurm.extra.push_back(word);
    if (config.slurm.worker_command.empty()) {
      std::error_code error;
      const auto beside = std::filesystem::read_symlink("/proc/self/exe", error).parent_path() / "pileflow";
      config.slurm.worker_command = !error && std::filesystem::exists(beside) ? beside.string() : "pileflow";
    }
    if (config.executor == "slurm" && config.users) {
      if (worker_key.empty()) {
        throw std::invalid_argument("--executor slurm with --users needs --worker-key PREFIX: the key pair its workers "
                                    "use, listed with the worker role in the users file");
      }
      pileflow::protocol::read_key_pair(worker_key);  // refuse a missing key now, not on every node
      config.slurm.worker_key = std::filesystem::absolute(worker_key).string();
      config.slurm.server_public_key = std::filesystem::absolute(server_key).string() + ".public";
    }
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
