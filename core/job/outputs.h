#pragma once
// A finished job's outputs: the files (written by core/analysis/writers.h), the fits as
// protobuf messages and the JSON summary that `pileflow run --json` prints.
#include <vector>

#include "core/analysis/simulation.h"
#include "core/job/run.h"

namespace pileflow::job {

struct RunSummary {
  bool settled = false;
  double settle_time_s = 0.0;
  double removed_volume = 0.0;  // mm^3 (3D) or mm^2 (2D)
  nlohmann::json mass_balance;  // DEM: profile volume against grains on the disk
};

// The analysis settings of a spec (radii, windows, v_vib, grain d) with the measured
// repose slope.
analysis::SimulationOptions analysis_options(const proto::JobSpec& spec, double repose_slope);

// Fills out.files (profiles.csv, settled_profile.csv, measurements.csv,
// velocity_profiles.csv, fits.json), out.result.fits and out.summary; out.result's run
// numbers must be set before.
void fill_outputs(const proto::JobSpec& spec, const analysis::ProfileSeries& series,
                  const std::vector<double>& settled_profile_mm, const analysis::AnalysisResult& analysis,
                  const RunSummary& summary, Output& out);

}  // namespace pileflow::job
