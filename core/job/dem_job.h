#pragma once
// The DEM side of a job (SPEC §5-§7): build the floor and the pile, settle it under
// gravity, ramp the vibration, run, and record what the analysis reads — the profile
// series at the spec's cadence and grain frames for the velocity profiles. Resumable
// from a checkpoint at any sample boundary with a bit-identical outcome.
#include <stdexcept>
#include <string>
#include <vector>

#include "core/analysis/frame.h"
#include "core/job/run.h"

namespace pileflow::job {

// Two frames of the grains in the analysis columns, whole vibration periods apart, with
// the surface profiles at both instants.
struct VelocityWindow {
  analysis::GrainFrame a, b;
  std::vector<double> h_a_mm, h_b_mm;
};

struct DemRecord {
  analysis::ProfileSeries series;          // from t = 0 (end of the ramp)
  std::vector<VelocityWindow> velocity_windows;
  std::vector<double> settled_profile_mm;  // the settled pile before vibration
  double repose_slope = 0.0;               // tan(theta_c) on the settled flanks
  bool settled = false;                    // the kinetic-energy criterion was met
  double settle_time_s = 0.0;              // simulated time spent settling
  std::uint64_t grains_initial = 0;
  double initial_grain_volume_mm3 = 0.0;   // all grains as filled (mm^2 in 2D)
  std::vector<double> removed_volume_at_sample_mm3;  // cumulative, one per profile frame
  std::uint64_t grains_removed = 0;
  double removed_volume_mm3 = 0.0;         // mm^2 (area) in 2D
  std::uint64_t steps = 0;
  std::uint64_t grain_steps = 0;           // grains (floor included) times steps, summed
  double stepping_s = 0.0;                 // wall time in the stepping loop only
  double simulated_s = 0.0;                // settle + ramp + run
  std::string state_hash;
};

// The displacement window of the velocity profiles: velocity_periods whole periods.
double velocity_window_s(const proto::JobSpec& spec);
// The nominal snapshot times after the ramp, k * snapshot_every_s up to duration_s
// (empty without snapshots); a snapshot is taken at the time step nearest each.
std::vector<double> snapshot_times_s(const proto::JobSpec& spec);

// A job checkpoint that cannot continue this run exactly: cut, corrupt (checksum, a count,
// an enum or a configuration out of bounds), for another spec, or written by another build.
// run_dem refuses it with a warning event and starts the job over.
class CheckpointRefused : public std::runtime_error {
 public:
  explicit CheckpointRefused(const std::string& why);
};

// Decodes a job checkpoint of this spec and discards it; throws CheckpointRefused. Without
// verify_checksum the content checks alone stand guard (for fuzzing the decoder behind the
// checksum).
void check_checkpoint(const std::string& bytes, const proto::JobSpec& spec, bool verify_checksum = true);

DemRecord run_dem(const proto::JobSpec& spec, const Hooks& hooks, const RunOptions& options);

}  // namespace pileflow::job
