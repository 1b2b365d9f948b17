#include "server/worker_endpoint.h"

#include <cstdio>
#include <iostream>
#include <sstream>

#include "server/initial_profile.h"
#include "proto/protocol.h"
#include "server/request_error.h"

namespace pileflow::server {
namespace {

std::string job_text(std::int64_t id) { return "job " + std::to_string(id); }

std::string seconds_text(double seconds) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.3g s", seconds);
  return buffer;
}

}  // namespace

std::map<std::string, std::string> parse_placement(const std::string& message) {
  std::map<std::string, std::string> values;
  std::istringstream words(message);
  std::string word;
  while (words >> word) {
    const auto equals = word.find('=');
    if (equals != std::string::npos && equals > 0) values[word.substr(0, equals)] = word.substr(equals + 1);
  }
  return values;
}

RemoteJobs::RemoteJobs(Store& store, const CheckpointFiles& checkpoints, int threads_per_job,
                       std::chrono::duration<double> heartbeat_timeout)
    : store_(store), checkpoints_(checkpoints), threads_per_job_(threads_per_job), heartbeat_timeout_(heartbeat_timeout) {}

void RemoteJobs::answer(const proto::Request& request, const std::string& caller, proto::Reply& reply) {
  switch (request.body_case()) {
    case proto::Request::kWorkerTake:
      return take(request.worker_take(), caller, reply);
    case proto::Request::kWorkerReport:
      return report(request.worker_report(), reply);
    case proto::Request::kWorkerFinish:
      return finish(request.worker_finish(), reply);
    default:
      throw RequestError(proto::BAD_REQUEST, "not a worker request");
  }
}

void RemoteJobs::record_placement(const Lease& lease) {
  std::string message = "worker=" + (lease.worker.empty() ? std::string("-") : lease.worker) +
                        " node=" + (lease.node.empty() ? std::string("-") : lease.node);
  if (!lease.slurm_job_id.empty()) message += " slurm_job_id=" + lease.slurm_job_id;
  message += " attempt=" + std::to_string(lease.attempt);
  store_.append_event(lease.job_id, "placement", message);
}

void RemoteJobs::fill_task(const proto::JobInfo& job, proto::Reply& reply) {
  auto& task = *reply.mutable_task();
  task.set_job_id(job.id());
  task.set_attempt(job.attempts());
  *task.mutable_spec() = job.spec();
  task.set_spec_hash(job.spec_hash());
  task.set_threads(static_cast<std::uint32_t>(threads_per_job_));
  task.set_heartbeat_timeout_s(heartbeat_timeout_.count());
  const auto loaded = checkpoints_.read(job.id(), job.spec_hash());
  if (loaded.checkpoint) {
    task.set_checkpoint(*loaded.checkpoint);
    store_.append_event(job.id(), "resumed",
                        "handed to its worker with its checkpoint (" + std::to_string(loaded.checkpoint->size()) +
                            " bytes)");
  } else if (!loaded.problem.empty()) {
    store_.append_event(job.id(), "warning", "checkpoint refused, starting over: " + loaded.problem);
  }
  if (auto csv = initial_profile_csv_for(store_, job.spec())) task.set_initial_profile_csv(std::move(*csv));
}

void RemoteJobs::take(const proto::WorkerTakeRequest& request, const std::string& caller, proto::Reply& reply) {
  const std::string worker = request.worker().empty() ? caller : request.worker();
  if (request.job_id() < 0) {
    throw RequestError(proto::BAD_REQUEST, "worker_take: job_id is a job id or 0 (any queued job), not " +
                                               std::to_string(request.job_id()));
  }
  std::optional<proto::JobInfo> job;
  if (request.job_id() == 0) {
    if (take_next_) job = take_next_();
    if (!job) return;  // nothing queued: no task
  } else {
    const std::int64_t id = request.job_id();
    const auto it = leases_.find(id);
    if (it != leases_.end() && !it->second.attached && !it->second.slurm_job_id.empty()) {
      // The worker of the Slurm batch job submitted for this attempt.
      if (request.slurm_job_id() != it->second.slurm_job_id) {
        throw RequestError(proto::CONFLICT, job_text(id) + " was handed to Slurm job " + it->second.slurm_job_id +
                                                ", not to " +
                                                (request.slurm_job_id().empty() ? std::string("a worker outside Slurm")
                                                                                : "Slurm job " + request.slurm_job_id()));
      }
      job = store_.job(id, false);
      if (!job || job->state() != protocol::kRunning || job->attempts() != it->second.attempt) {
        throw RequestError(proto::CONFLICT, job_text(id) + " is no longer waiting for this worker");
      }
    } else if (it != leases_.end()) {
      throw RequestError(proto::CONFLICT, job_text(id) + " is already taken by worker " + it->second.worker);
    } else {
      const auto current = store_.job(id, false);
      if (!current) throw RequestError(proto::NOT_FOUND, "no " + job_text(id));
      if (current->state() != protocol::kQueued) {
        throw RequestError(proto::CONFLICT, job_text(id) + " is " + current->state() + ", not queued; a worker takes a queued job");
      }
      job = store_.start(id);
      if (!job) throw RequestError(proto::CONFLICT, job_text(id) + " was just taken by another worker");
    }
  }
  Lease& lease = leases_[job->id()];
  lease.job_id = job->id();
  lease.attempt = job->attempts();
  lease.spec_hash = job->spec_hash();
  lease.worker = worker;
  lease.node = request.node();
  if (!request.slurm_job_id().empty()) lease.slurm_job_id = request.slurm_job_id();
  lease.attached = true;
  lease.last_heard = Clock::now();
  record_placement(lease);
  try {
    fill_task(*job, reply);
  } catch (const std::exception& e) {
    // The job cannot be handed out (its initial profile is missing): it fails like a local one.
    leases_.erase(job->id());
    store_.finish_failed(job->id(), e.what());
    reply.clear_task();
  }
}

Lease& RemoteJobs::current_lease(std::int64_t job_id, std::uint32_t attempt) {
  const auto it = leases_.find(job_id);
  if (it == leases_.end() || it->second.attempt != attempt || !it->second.attached) {
    throw RequestError(proto::CONFLICT, job_text(job_id) + " attempt " + std::to_string(attempt) +
                                            " is not leased to a worker any more (it was given up, cancelled or "
                                            "finished); whatever it sends is refused");
  }
  it->second.last_heard = Clock::now();
  return it->second;
}

void RemoteJobs::save_checkpoint(const Lease& lease, const std::string& bytes, double sim_time_s) {
  if (bytes.empty()) return;
  try {
    checkpoints_.write(lease.job_id, lease.spec_hash, bytes);
    store_.append_event(lease.job_id, "checkpoint",
                        "received " + std::to_string(bytes.size()) + " bytes from worker " + lease.worker + ", saved to " +
                            checkpoints_.path(lease.job_id).filename().string(),
                        sim_time_s);
  } catch (const std::runtime_error& e) {
    store_.append_event(lease.job_id, "warning", std::string("checkpoint not written: ") + e.what(), sim_time_s);
  }
}

void RemoteJobs::report(const proto::WorkerReportRequest& request, proto::Reply& reply) {
  const Lease& lease = current_lease(request.job_id(), request.attempt());
  for (const auto& event : request.events()) {
    store_.append_event(lease.job_id, event.kind(), event.message(), event.sim_time_s());
  }
  save_checkpoint(lease, request.checkpoint(), request.checkpoint_sim_time_s());
  if (!request.stage().empty()) store_.set_progress(lease.job_id, request.progress(), request.stage());
  reply.set_cancel_job(lease.cancel_requested);
}

void RemoteJobs::finish(const proto::WorkerFinishRequest& request, proto::Reply& reply) {
  // A retry of an outcome already stored (its reply was lost) is answered, not refused.
  if (const auto done = handed_in_.find(request.job_id());
      done != handed_in_.end() && done->second == request.attempt() && !leases_.count(request.job_id())) {
    reply.set_message(job_text(request.job_id()) + " attempt " + std::to_string(request.attempt()) +
                      ": its outcome was recorded already");
    return;
  }
  Lease lease = current_lease(request.job_id(), request.attempt());
  const std::int64_t id = lease.job_id;
  for (const auto& event : request.events()) store_.append_event(id, event.kind(), event.message(), event.sim_time_s());
  const std::string& outcome = request.outcome();
  if (outcome == protocol::kSucceeded) {
    job::Output output;
    output.result = request.result();
    try {
      output.summary = nlohmann::json::parse(output.result.summary_json());
    } catch (const std::exception& e) {
      throw RequestError(proto::BAD_REQUEST, "worker_finish: the result's summary_json is not JSON: " +
                                                 std::string(e.what()));
    }
    for (const auto& [name, content] : request.files()) output.files.emplace(name, content);
    store_.finish_succeeded(id, output);
    checkpoints_.remove(id);
  } else if (outcome == protocol::kFailed) {
    store_.finish_failed(id, request.error().empty() ? "the worker gave no reason" : request.error());
    checkpoints_.remove(id);
  } else if (outcome == protocol::kCancelled || (outcome == "interrupted" && lease.cancel_requested)) {
    store_.finish_cancelled(id);
    checkpoints_.remove(id);
  } else if (outcome == "interrupted") {
    save_checkpoint(lease, request.checkpoint(), request.checkpoint_sim_time_s());
    store_.requeue(id, "worker " + lease.worker + " was stopped (" +
                           (request.error().empty() ? std::string("interrupted") : request.error()) +
                           "); resumes from its checkpoint");
  } else {
    throw RequestError(proto::BAD_REQUEST, "worker_finish: outcome " + outcome +
                                               " is not one of succeeded, failed, cancelled, interrupted");
  }
  leases_.erase(id);
  handed_in_[id] = lease.attempt;
  reply.set_message(job_text(id) + " " + outcome + " recorded");
}

void RemoteJobs::expect(const proto::JobInfo& job, const std::string& slurm_job_id) {
  Lease& lease = leases_[job.id()];
  lease = Lease{};
  lease.job_id = job.id();
  lease.attempt = job.attempts();
  lease.spec_hash = job.spec_hash();
  lease.slurm_job_id = slurm_job_id;
  lease.last_heard = Clock::now();
  record_placement(lease);
}

bool RemoteJobs::cancel(std::int64_t job_id) {
  const auto it = leases_.find(job_id);
  if (it == leases_.end()) return false;
  it->second.cancel_requested = true;
  if (release_) release_(it->second);
  return true;
}

void RemoteJobs::give_up(std::int64_t job_id, const std::string& reason) {
  const auto it = leases_.find(job_id);
  if (it == leases_.end()) return;
  const Lease lease = it->second;
  leases_.erase(it);
  try {
    if (lease.cancel_requested) {
      store_.finish_cancelled(job_id);
      checkpoints_.remove(job_id);
    } else {
      store_.requeue(job_id, reason + "; resumes from the last checkpoint received");
    }
  } catch (const std::exception& e) {
    std::cerr << "pileflowd: " << job_text(job_id) << ": cannot requeue it (" << reason << "): " << e.what() << "\n";
  }
}

void RemoteJobs::fail(std::int64_t job_id, const std::string& message) {
  if (leases_.erase(job_id) == 0) return;
  try {
    store_.finish_failed(job_id, message);
    checkpoints_.remove(job_id);
  } catch (const std::exception& e) {
    std::cerr << "pileflowd: " << job_text(job_id) << ": cannot record its failure (" << message << "): " << e.what() << "\n";
  }
}

void RemoteJobs::set_node(std::int64_t job_id, const std::string& node) {
  const auto it = leases_.find(job_id);
  if (it == leases_.end() || node.empty() || it->second.node == node) return;
  it->second.node = node;
}

void RemoteJobs::check_heartbeats() {
  const auto now = Clock::now();
  std::vector<Lease> lost;
  for (const auto& [id, lease] : leases_) {
    if (lease.attached && now - lease.last_heard > heartbeat_timeout_) lost.push_back(lease);
  }
  for (const auto& lease : lost) {
    if (release_) release_(lease);
    give_up(lease.job_id, "worker " + lease.worker + " sent no heartbeat for " +
                              seconds_text(heartbeat_timeout_.count()));
  }
}

void RemoteJobs::shut_down() {
  std::vector<Lease> all;
  for (const auto& [id, lease] : leases_) all.push_back(lease);
  for (const auto& lease : all) {
    if (release_) release_(lease);
    give_up(lease.job_id, "the daemon stopped while a remote worker ran it");
  }
}

void RemoteJobs::describe(proto::JobInfo& job) const {
  if (const auto it = leases_.find(job.id()); it != leases_.end()) {
    job.set_slurm_job_id(it->second.slurm_job_id);
    job.set_node(it->second.node);
    job.set_worker(it->second.worker);
    return;
  }
  // The newest placement event: events come oldest first, so the last one found wins.
  std::int64_t after = 0;
  for (;;) {
    const auto events = store_.events(job.id(), after, protocol::kMaxEventsLimit);
    for (const auto& event : events) {
      if (event.kind() != "placement") continue;
      auto values = parse_placement(event.message());
      job.set_slurm_job_id(values["slurm_job_id"]);
      job.set_node(values["node"] == "-" ? std::string() : values["node"]);
      job.set_worker(values["worker"] == "-" ? std::string() : values["worker"]);
    }
    if (events.size() < protocol::kMaxEventsLimit) return;
    after = events.back().id();
  }
}

}  // namespace pileflow::server
