#pragma once
// The daemon's side of remote workers (`pileflow worker`): it hands a job out under a
// lease (the job's attempt number), takes progress, events and checkpoints (stored beside
// the store, like the local executor's), and stores the outcome. A lease ends with the
// outcome, a cancel, or when the daemon gives the worker up (no heartbeat, or its Slurm
// job ended without a result); the job then goes back to the queue and resumes from the
// last checkpoint received, and whatever that worker sends later is refused.
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "pileflow.pb.h"
#include "server/checkpoint_file.h"
#include "server/store.h"

namespace pileflow::server {

struct Lease {
  std::int64_t job_id = 0;
  std::uint32_t attempt = 0;
  std::string spec_hash;
  std::string worker, node, slurm_job_id;
  bool attached = false;  // a worker has taken it (a Slurm job's worker may not have started yet)
  bool cancel_requested = false;
  std::chrono::steady_clock::time_point last_heard;
};

class RemoteJobs {
 public:
  using Clock = std::chrono::steady_clock;
  // Starts the next queued job (the scheduler's pick), or nullopt when none is queued.
  using TakeNext = std::function<std::optional<proto::JobInfo>()>;
  // Called when a lease ends without an outcome (given up, cancelled): stops its Slurm job.
  using Release = std::function<void(const Lease&)>;

  RemoteJobs(Store& store, const CheckpointFiles& checkpoints, int threads_per_job,
             std::chrono::duration<double> heartbeat_timeout);

  void set_take_next(TakeNext take_next) { take_next_ = std::move(take_next); }
  void set_release(Release release) { release_ = std::move(release); }

  // Answers worker_take, worker_report and worker_finish; throws RequestError.
  void answer(const proto::Request& request, const std::string& caller, proto::Reply& reply);

  // A job just started (store.start) for a Slurm batch job whose worker is yet to come.
  void expect(const proto::JobInfo& job, const std::string& slurm_job_id);
  // Marks a remote job cancelled: its worker is told so, its Slurm job stopped. False when
  // no remote worker holds the job.
  bool cancel(std::int64_t job_id);
  // The lease ends without a result: the job goes back to the queue (reason in its log).
  void give_up(std::int64_t job_id, const std::string& reason);
  // The lease ends and the job fails with this message.
  void fail(std::int64_t job_id, const std::string& message);
  // A Slurm job's node as squeue reports it.
  void set_node(std::int64_t job_id, const std::string& node);
  // Gives up attached workers not heard from within the heartbeat timeout.
  void check_heartbeats();
  // The daemon stops: every leased job goes back to the queue.
  void shut_down();

  const std::map<std::int64_t, Lease>& leases() const { return leases_; }
  // Fills slurm_job_id, node and worker of a job: from its lease while it has one, else
  // from its log (the last placement event).
  void describe(proto::JobInfo& job) const;

 private:
  void take(const proto::WorkerTakeRequest& request, const std::string& caller, proto::Reply& reply);
  void report(const proto::WorkerReportRequest& request, proto::Reply& reply);
  void finish(const proto::WorkerFinishRequest& request, proto::Reply& reply);
  Lease& current_lease(std::int64_t job_id, std::uint32_t attempt);
  void save_checkpoint(const Lease& lease, const std::string& bytes, double sim_time_s);
  void fill_task(const proto::JobInfo& job, proto::Reply& reply);
  void record_placement(const Lease& lease);

  Store& store_;
  const CheckpointFiles& checkpoints_;
  int threads_per_job_;
  std::chrono::duration<double> heartbeat_timeout_;
  TakeNext take_next_;
  Release release_;
  std::map<std::int64_t, Lease> leases_;
  std::map<std::int64_t, std::uint32_t> handed_in_;  // job -> attempt whose outcome was stored
};

// "key=value key=value" of a placement event, for describe().
std::map<std::string, std::string> parse_placement(const std::string& message);

}  // namespace pileflow::server
