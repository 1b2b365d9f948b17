#pragma once
// Runs one job on a worker thread: resumes from its checkpoint file if one is valid,
// feeds progress and simulation events into the store, writes checkpoints, and ends the
// job succeeded (with its result set), failed (with the core's message), cancelled, or
// back in the queue when the daemon is shutting down. Its grain snapshots and its settled
// pile for LAMMPS go to `files` (kept on success, removed on failure or cancel).
#include "pileflow.pb.h"
#include "server/checkpoint_file.h"
#include "server/job_files.h"
#include "server/store.h"
#include "server/worker_pool.h"

namespace pileflow::server {

void execute_job(Store& store, const CheckpointFiles& checkpoints, const JobFiles& files, const proto::JobInfo& job,
                 int threads,
                 const JobFlags& flags);

}  // namespace pileflow::server
