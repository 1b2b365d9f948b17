#include "core/job/run.h"

#include <chrono>
#include <cmath>

#include "core/analysis/profile_ops.h"
#include "core/analysis/simulation.h"
#include "core/job/dem_job.h"
#include "core/job/outputs.h"
#include "core/job/spec.h"
#include "core/ndt/from_spec.h"
#include "core/ndt/solve.h"
#include "core/util/build_info.h"

namespace pileflow::job {
namespace {

using Clock = std::chrono::steady_clock;

std::vector<analysis::VelocityProfile> velocity_profiles(const proto::JobSpec& spec, const DemRecord& record) {
  std::vector<analysis::VelocityProfile> out;
  for (const VelocityWindow& w : record.velocity_windows) {
    if (w.b.id.empty() && !w.a.id.empty()) continue;  // window never closed
    const auto h = analysis::mean_profile(w.h_a_mm, w.h_b_mm);
    for (double r : analysis_radii_mm(spec)) {
      out.push_back(analysis::velocity_profile(w.a, w.b, h, record.series.grid, r, spec.column_width_mm(),
                                               spec.grain_diameter_mm()));
    }
  }
  return out;
}

// SPEC §6-§7 mass balance: the grains on the disk (filled volume minus what left it) over
// the volume under the profile is the pile's bulk packing fraction; were it constant, the
// profile volume would follow the removals exactly. The mismatch is what the pile's own
// dilation or compaction under vibration contributes to the measured fluxes.
nlohmann::json mass_balance(const DemRecord& record) {
  const auto& series = record.series;
  if (series.h_mm.empty() || record.removed_volume_at_sample_mm3.size() != series.h_mm.size()) return nullptr;
  const double profile_start = analysis::profile_volume(series.grid, series.h_mm.front());
  const double profile_end = analysis::profile_volume(series.grid, series.h_mm.back());
  const double grains_start = record.initial_grain_volume_mm3 - record.removed_volume_at_sample_mm3.front();
  const double grains_end = record.initial_grain_volume_mm3 - record.removed_volume_at_sample_mm3.back();
  if (!(profile_start > 0.0) || !(profile_end > 0.0)) return nullptr;
  const double packing_start = grains_start / profile_start;
  const double predicted_end = grains_end / packing_start;
  return {{"profile_volume_start", profile_start},
          {"profile_volume_end", profile_end},
          {"grain_volume_start", grains_start},
          {"grain_volume_end", grains_end},
          {"removed_volume_during_run", grains_start - grains_end},
          {"packing_fraction_start", packing_start},
          {"packing_fraction_end", grains_end / profile_end},
          {"profile_volume_end_predicted", predicted_end},
          {"relative_mismatch", (profile_end - predicted_end) / profile_start}};
}

Output run_dem_job(const proto::JobSpec& spec, const Hooks& hooks, const RunOptions& options) {
  const auto start = Clock::now();
  DemRecord record = run_dem(spec, hooks, options);
  if (hooks.progress) hooks.progress({0.98, "analyse", record.simulated_s});
  const auto profiles = velocity_profiles(spec, record);
  const analysis::AnalysisResult analysis =
      analysis::analyze_simulation(record.series, profiles, analysis_options(spec, record.repose_slope));
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();

  Output out;
  proto::Result& r = out.result;
  r.set_grains_initial(record.grains_initial);
  r.set_grains_removed(record.grains_removed);
  r.set_repose_slope(record.repose_slope);
  r.set_steps(record.steps);
  r.set_simulated_s(record.simulated_s);
  r.set_wall_s(wall);
  // The stepping loop only: setup (filling the pile), analysis and output excluded.
  r.set_grain_steps_per_s(record.stepping_s > 0 ? static_cast<double>(record.grain_steps) / record.stepping_s : 0.0);
  r.set_state_hash(record.state_hash);
  RunSummary summary{record.settled, record.settle_time_s, record.removed_volume_mm3, mass_balance(record)};
  fill_outputs(spec, record.series, record.settled_profile_mm, analysis, summary, out);
  const auto times = snapshot_times_s(spec);
  if (!times.empty()) {
    // The snapshot frames by name (without the format's extension) and nominal time; the
    // files themselves are the caller's (the daemon keeps them beside its store).
    nlohmann::json frames = nlohmann::json::array();
    for (std::size_t k = 0; k < times.size(); ++k) {
      frames.push_back({{"name", interop::snapshot_stem(static_cast<std::uint32_t>(k))}, {"t_s", times[k]}});
    }
    out.summary["snapshots"] = {{"every_s", spec.snapshot_every_s()}, {"frames", frames}};
    r.set_summary_json(out.summary.dump());
  }
  return out;
}

Output run_ndt_job(const proto::JobSpec& spec, const Hooks& hooks, const RunOptions& options) {
  const auto start = Clock::now();
  const ndt::Problem problem = ndt::problem_from_spec(spec, options.initial_profile);
  const ndt::Solution solution = ndt::solve(problem, [&](const ndt::SolveProgress& p) {
    if (hooks.cancelled && hooks.cancelled()) throw Cancelled();
    if (hooks.progress) hooks.progress({0.98 * p.fraction, "ndt", p.sim_time_s});
  });
  const analysis::AnalysisResult analysis =
      analysis::analyze_simulation(solution.profiles, {}, analysis_options(spec, spec.ndt_mu()));
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  Output out;
  proto::Result& r = out.result;
  r.set_repose_slope(spec.ndt_mu());
  r.set_steps(solution.stats.steps);
  r.set_simulated_s(spec.duration_s());
  r.set_wall_s(wall);
  // The continuum run's own state: the last profile.
  std::uint64_t h = 1469598103934665603ULL;
  for (const auto& frame : solution.profiles.h_mm) h = fnv1a64(frame.data(), frame.size() * sizeof(double), h);
  r.set_state_hash(hex64(h));
  const double outflow = solution.outflow_volume.empty() ? 0.0 : solution.outflow_volume.back();
  RunSummary summary{true, 0.0, outflow, nullptr};
  std::vector<double> initial = solution.profiles.h_mm.empty() ? std::vector<double>{} : solution.profiles.h_mm.front();
  fill_outputs(spec, solution.profiles, initial, analysis, summary, out);
  return out;
}

}  // namespace

proto::Provenance provenance() {
  const util::BuildInfo& b = util::build_info();
  proto::Provenance p;
  p.set_version(b.version);
  p.set_revision(b.revision);
  p.set_compiler(b.compiler);
  p.set_flags(b.flags);
  p.set_build_type(b.build_type);
  p.set_physics_version(static_cast<std::uint32_t>(b.physics_version));
  return p;
}

nlohmann::json provenance_json(const proto::Provenance& p) {
  return {{"version", p.version()},   {"revision", p.revision()},     {"compiler", p.compiler()},
          {"flags", p.flags()},       {"build_type", p.build_type()}, {"physics_version", p.physics_version()}};
}

Output run(const proto::JobSpec& spec, const Hooks& hooks, const RunOptions& options) {
  validate(spec);
  Output out;
  switch (spec.model()) {
    case proto::MODEL_DEM:
      out = run_dem_job(spec, hooks, options);
      break;
    case proto::MODEL_NDT:
      out = run_ndt_job(spec, hooks, options);
      break;
    case proto::Model_INT_MIN_SENTINEL_DO_NOT_USE_:
    case proto::Model_INT_MAX_SENTINEL_DO_NOT_USE_:
      throw SpecError("model", std::to_string(spec.model()), "dem or ndt");
  }
  *out.result.mutable_provenance() = provenance();
  out.summary["provenance"] = provenance_json(out.result.provenance());
  return out;
}

}  // namespace pileflow::job
