#pragma once
// core::job::run: turns a JobSpec into a result — build, settle, vibrate, sample, analyse
// (DEM), or solve the continuum model (NDT) — with progress, events, a cancel flag and
// checkpoint hooks. No I/O: checkpoints are handed out as bytes.
#include <chrono>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "core/dem/world.h"
#include "core/interop/snapshot.h"
#include "core/ndt/problem.h"
#include "pileflow.pb.h"

namespace pileflow::job {

struct Progress {
  double fraction = 0.0;  // 0..1 over the whole job
  std::string stage;      // build, settle, ramp, vibrate, analyse
  double sim_time_s = 0.0;
};

struct EventNote {
  std::string kind;  // settled, ramp_done, checkpoint, removed, warning
  std::string message;
  double sim_time_s = 0.0;
};

// Thrown when hooks.cancelled() turned true; no checkpoint is written.
class Cancelled : public std::runtime_error {
 public:
  Cancelled() : std::runtime_error("cancelled") {}
};

// Thrown after a checkpoint was handed out because hooks.interrupted() turned true
// (a daemon shutting down); resuming from that checkpoint continues the same run.
class Interrupted : public std::runtime_error {
 public:
  Interrupted() : std::runtime_error("interrupted; resume from the last checkpoint") {}
};

struct Hooks {
  std::function<void(const Progress&)> progress;
  std::function<void(const EventNote&)> event;
  std::function<bool()> cancelled;
  std::function<bool()> interrupted;
  // Receives the serialised job state; resuming from it gives the uninterrupted result.
  std::function<void(std::string&& checkpoint)> checkpoint;
  // Called once with the settled pile (DEM), the floor's ramp set to start at that instant:
  // what `pileflow run --export-lammps` hands to LAMMPS (core/job/lammps_export.h).
  std::function<void(const dem::World&)> settled;
  // Called with every grain snapshot (spec snapshot_every_s > 0, DEM), at t = k * every
  // from the ramp's end to duration_s. After a resume from a checkpoint the snapshot due
  // next is handed out again, equal to the bit; the caller writes it (over the old one).
  std::function<void(const interop::GrainSnapshot&)> snapshot;
  // Wall time between checkpoints; zero takes the spec's checkpoint_every_s.
  std::chrono::duration<double> checkpoint_every{0.0};
};

struct RunOptions {
  int threads = 1;                     // does not change the result (bit for bit)
  std::size_t parallel_minimum = dem::World::kDefaultParallelMinimum;  // loops over fewer items run on one thread
  const std::string* resume = nullptr;  // a checkpoint from Hooks::checkpoint
  // The continuum model's initial profile when the spec says ndt_initial = "job:<id>"
  // (the stored settled profile of that job, looked up by the caller).
  const ndt::SampledProfile* initial_profile = nullptr;
};

// This build's provenance (core/util/build_info.h), as stored with every result.
proto::Provenance provenance();
nlohmann::json provenance_json(const proto::Provenance& p);

struct Output {
  proto::Result result;                      // summary numbers and fits
  nlohmann::json summary;                    // what `pileflow run --json` prints
  std::map<std::string, std::string> files;  // profiles.csv, measurements.csv, ...
};

// Validates the spec (SpecError), then runs it. Numerical blow-ups throw
// dem::BlowUp with the step, time, grain and quantity.
Output run(const proto::JobSpec& spec, const Hooks& hooks, const RunOptions& options);

}  // namespace pileflow::job
