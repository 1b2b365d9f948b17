#pragma once
// The Slurm executor (`pileflowd --executor slurm`): each dispatched job becomes one
// Slurm batch job (sbatch) running `pileflow worker --job ID` with the job's threads as
// --cpus-per-task. The daemon follows its Slurm jobs with squeue and scontrol (no sacct:
// a cluster without accounting has none); one that ends FAILED, CANCELLED (not by us),
// NODE_FAIL, PREEMPTED, TIMEOUT, or in any way without a result puts its job back in the
// queue. `pileflow cancel` runs scancel.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "pileflow.pb.h"
#include "server/worker_endpoint.h"

namespace pileflow::server {

struct SlurmConfig {
  std::string partition;                 // --slurm-partition; empty: the cluster's default
  int threads = 1;                       // --cpus-per-task: the daemon's --threads-per-job
  int max_jobs = 64;                     // --slurm-max-jobs: Slurm jobs of ours at once
  std::vector<std::string> extra;        // --slurm-extra, split at spaces: more sbatch options
  std::string worker_command;            // the pileflow binary on the nodes
  std::string worker_endpoint;           // the endpoint workers connect to
  std::string worker_key;                // the workers' key pair PREFIX (CURVE)
  std::string server_public_key;         // the file with the daemon's public key (CURVE)
  std::filesystem::path output_directory;  // the batch jobs' stdout/stderr
};

// A program's exit status and output; throws std::runtime_error when it cannot start.
struct CommandOutput {
  int status = -1;
  std::string out, err;
};
CommandOutput run_command(const std::vector<std::string>& argv);

// One line of `scontrol show job -o`, as key=value.
std::string scontrol_field(const std::string& line, const std::string& key);

class SlurmExecutor {
 public:
  SlurmExecutor(SlurmConfig config, RemoteJobs& remote);

  // Slurm jobs of ours still in Slurm's queue.
  int active() const;
  bool can_submit() const { return active() < config_.max_jobs; }
  // Submits the just-started job; on refusal the job fails with sbatch's message, so a
  // broken configuration shows at once instead of looping. Returns false then.
  bool submit(const proto::JobInfo& job, Store& store);
  // Asks squeue (and scontrol for the ones squeue no longer lists) about our Slurm jobs,
  // at most every few seconds; ended ones without a result give their jobs up.
  void follow();
  // scancel, remembered so the end that follows is ours, not a loss.
  void cancel(const Lease& lease);
  // After a restart: Slurm jobs recorded for jobs that were running are stopped.
  void cancel_stale(const std::vector<std::string>& slurm_job_ids);

 private:
  void ended(std::int64_t job_id, const std::string& slurm_job_id, const std::string& state);

  SlurmConfig config_;
  RemoteJobs& remote_;
  std::set<std::string> cancelled_by_us_;
  std::map<std::int64_t, int> unreached_starts_;  // Slurm jobs ended before their worker came
  std::chrono::steady_clock::time_point next_follow_{};
};

}  // namespace pileflow::server
