#include "server/job_runner.h"

#include <chrono>
#include <iostream>

#include "core/job/lammps_export.h"
#include "core/job/run.h"
#include "core/job/spec.h"
#include "server/initial_profile.h"
#include "proto/protocol.h"
#include "core/util/gzip.h"

namespace pileflow::server {
namespace {

// Stores a failure; if even that fails the job is left running and the next start of the
// daemon requeues it.
void record_failure(Store& store, std::int64_t id, const std::string& message) {
  try {
    store.finish_failed(id, message);
  } catch (const std::exception& e) {
    std::cerr << "pileflowd: job " << id << ": cannot record its failure (" << message << "): " << e.what() << "\n";
  }
}

}  // namespace

void execute_job(Store& store, const CheckpointFiles& checkpoints, const JobFiles& files, const proto::JobInfo& job,
                 int threads,
                 const JobFlags& flags) {
  const std::int64_t id = job.id();
  using Clock = std::chrono::steady_clock;
  auto last_progress_write = Clock::time_point{};
  double last_sim_time_s = 0.0;

  job::Hooks hooks;
  hooks.progress = [&](const job::Progress& progress) {
    last_sim_time_s = progress.sim_time_s;
    const auto now = Clock::now();
    if (now - last_progress_write < protocol::kProgressWriteInterval) return;
    last_progress_write = now;
    store.set_progress(id, progress.fraction, progress.stage);
  };
  hooks.event = [&](const job::EventNote& note) { store.append_event(id, note.kind, note.message, note.sim_time_s); };
  hooks.cancelled = [&] { return flags.cancel.load(); };
  hooks.interrupted = [&] { return flags.interrupt->load(); };
  hooks.checkpoint = [&](std::string&& bytes) {
    try {
      checkpoints.write(id, job.spec_hash(), bytes);
      store.append_event(id, "checkpoint",
                         "saved " + std::to_string(bytes.size()) + " bytes to " +
                             checkpoints.path(id).filename().string(),
                         last_sim_time_s);
    } catch (const std::runtime_error& e) {
      store.append_event(id, "warning", std::string("checkpoint not written: ") + e.what(), last_sim_time_s);
    }
  };

  // Written beside the store, never into it; a failure to write one is an error of the
  // job (its result would lack files it promises).
  // Only where the job has a LAMMPS counterpart (job::lammps_export_refusal).
  if (job::lammps_export_refusal(job.spec()).empty()) {
    hooks.settled = [&](const dem::World& world) {
      for (const auto& [name, content] : job::lammps_export(job.spec(), world)) files.write(id, name, content);
    };
  }
  hooks.snapshot = [&](const interop::GrainSnapshot& snapshot) {
    files.write(id, interop::snapshot_stem(snapshot.index) + ".dump.gz", util::gzip(interop::snapshot_dump(snapshot)));
  };

  job::RunOptions options;
  options.threads = threads;
  const auto loaded = checkpoints.read(id, job.spec_hash());
  if (loaded.checkpoint) {
    options.resume = &*loaded.checkpoint;
    store.append_event(id, "resumed",
                       "resuming from its checkpoint (" + std::to_string(loaded.checkpoint->size()) + " bytes)");
  } else if (!loaded.problem.empty()) {
    store.append_event(id, "warning", "checkpoint refused, starting over: " + loaded.problem);
  }

  try {
    const auto initial_profile = initial_profile_for(store, job.spec());
    if (initial_profile) options.initial_profile = &*initial_profile;
    job::Output output = job::run(job.spec(), hooks, options);
    // Only for the linear law: the LAMMPS script has no counterpart of the other laws.
  if (job.spec().model() == proto::MODEL_DEM && job.spec().contact_law() == proto::CONTACT_LAW_LINEAR) {
      // What the job keeps beside the store, as `pileflow export --snapshots / --lammps` fetch it.
      output.summary["job_files"] = files.list(id);
      output.result.set_summary_json(output.summary.dump());
    }
    store.finish_succeeded(id, output);
    checkpoints.remove(id);
  } catch (const job::Cancelled&) {
    store.finish_cancelled(id);
    checkpoints.remove(id);
    files.remove(id);
  } catch (const job::Interrupted&) {
    store.requeue(id, "interrupted by the daemon shutting down; resumes from its checkpoint");
  } catch (const std::exception& e) {
    record_failure(store, id, e.what());
    checkpoints.remove(id);
    files.remove(id);
  }
}

}  // namespace pileflow::server
