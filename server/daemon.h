#pragma once
// pileflowd's one poll loop: a ROUTER socket for requests, a ZAP socket for CURVE
// authentication (with --users), and the scheduler tick that hands queued jobs to idle
// workers. The loop exits when the stop flag turns true; running jobs then checkpoint
// and go back to the queue.
#include <atomic>
#include <filesystem>
#include <optional>
#include <string>

#include "server/executor_slurm.h"
#include "proto/keys.h"

namespace pileflow::server {

struct DaemonConfig {
  std::filesystem::path database;
  std::string endpoint;
  int workers = 1;
  int threads_per_job = 1;
  // How much lower than the jobs' the request loop (and libzmq's I/O thread) runs: a
  // nice increment, 0 to 19 (docs/service.md, "Request priority").
  int request_nice = 19;
  std::optional<protocol::Users> users;       // CURVE required when set
  std::optional<protocol::KeyPair> server_keys;
  // Remote workers and Slurm (docs/service.md, "Remote workers and Slurm").
  std::string executor = "local";   // local: threads in the daemon; slurm: one sbatch per job
  SlurmConfig slurm;                // with executor slurm
  double worker_timeout_s = 30.0;   // a remote worker unheard this long is given up
};

// Throws std::invalid_argument when the endpoint is not loopback and no users are given.
void check_endpoint_allowed(const std::string& endpoint, bool have_users);

// Runs until stop is true. Throws for a store that cannot be opened or an endpoint that
// cannot be bound.
void serve(const DaemonConfig& config, const std::atomic<bool>& stop);

}  // namespace pileflow::server
