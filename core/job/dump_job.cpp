#include "core/job/dump_job.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/analysis/measurements.h"
#include "core/analysis/profile_ops.h"
#include "core/analysis/simulation.h"
#include "core/analysis/slope.h"
#include "core/analysis/surface_profile.h"
#include "core/analysis/velocity_profile.h"
#include "core/job/dem_job.h"
#include "core/job/outputs.h"
#include "core/job/spec.h"

namespace pileflow::job {
namespace {

void require_positive(const char* option, double value) {
  if (!(value > 0.0) || !std::isfinite(value)) {
    throw std::invalid_argument("invalid " + std::string(option) + " = " + format_number(value) +
                                ": allowed a finite number > 0");
  }
}

void check(const DumpSetup& s) {
  if (s.dimension != 2 && s.dimension != 3) {
    throw std::invalid_argument("invalid --dimension = " + std::to_string(s.dimension) + ": allowed 2 or 3");
  }
  if (s.up != 'y' && s.up != 'z') {
    throw std::invalid_argument(std::string("invalid --up = ") + s.up + ": allowed y or z");
  }
  require_positive("--length-mm", s.length_mm);
  require_positive("--time-s", s.time_s);
  require_positive("--timestep", s.timestep);
  require_positive("--disk-radius-mm", s.disk_radius_mm);
  require_positive("--amplitude-mm", s.amplitude_mm);
  require_positive("--frequency-hz", s.frequency_hz);
  if (!std::isnan(s.grain_diameter_mm)) require_positive("--grain-diameter-mm", s.grain_diameter_mm);
  if (!std::isnan(s.repose_slope)) require_positive("--repose-slope", s.repose_slope);
}

// The spec our analysis reads its settings from: a DEM job of the dump's geometry.
proto::JobSpec spec_of(const DumpSetup& s, double grain_d_mm, double duration_s, double frame_rate_hz) {
  proto::JobSpec spec = preset(s.dimension == 2 ? "paper-2d" : "paper-3d");
  spec.clear_preset();
  spec.set_disk_radius_mm(s.disk_radius_mm);
  spec.set_grain_diameter_mm(grain_d_mm);
  spec.set_amplitude_mm(s.amplitude_mm);
  spec.set_frequency_hz(s.frequency_hz);
  spec.set_duration_s(duration_s);
  spec.set_sample_rate_hz(frame_rate_hz);
  spec.set_flux_window_s(s.flux_window_s);
  spec.set_slope_half_window_mm(s.slope_half_window_mm);
  spec.set_column_width_mm(s.column_width_mm);
  spec.set_velocity_periods(s.velocity_periods);
  for (double r : s.radii_mm) spec.add_analysis_r_mm(r);
  validate(spec);
  return spec;
}

// Index of the frame nearest t within tolerance, or -1.
long nearest(const std::vector<DumpGrains>& frames, double t, double tolerance) {
  long best = -1;
  double best_gap = tolerance;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const double gap = std::abs(frames[k].frame.t_s - t);
    if (gap <= best_gap) best = static_cast<long>(k), best_gap = gap;
  }
  return best;
}

}  // namespace

std::vector<DumpGrains> dump_grains(const std::vector<interop::DumpFrame>& frames, const DumpSetup& setup) {
  check(setup);
  // Our axes from the dump's: x stays x; the up axis is our z; in 3D the remaining one is y.
  const bool up_z = setup.up == 'z';
  std::vector<DumpGrains> out;
  out.reserve(frames.size());
  for (const auto& f : frames) {
    DumpGrains g;
    const double steps = static_cast<double>(f.step) - static_cast<double>(setup.start_step);
    g.frame.t_s = steps * setup.timestep * setup.time_s;
    if (f.diameter.empty() && std::isnan(setup.grain_diameter_mm)) {
      throw std::invalid_argument("the dump (step " + std::to_string(f.step) +
                                  ") has no diameter or radius column: give --grain-diameter-mm");
    }
    const double speed = setup.length_mm / setup.time_s;
    for (std::size_t i = 0; i < f.size(); ++i) {
      if (!f.type.empty() &&
          std::find(setup.exclude_types.begin(), setup.exclude_types.end(), f.type[i]) != setup.exclude_types.end()) {
        continue;
      }
      const double horizontal = up_z ? f.y[i] : f.z[i];
      const double vertical = up_z ? f.z[i] : f.y[i];
      g.frame.id.push_back(f.id[i]);
      g.frame.x.push_back(f.x[i] * setup.length_mm);
      g.frame.y.push_back(setup.dimension == 2 ? 0.0 : horizontal * setup.length_mm);
      g.frame.z.push_back(vertical * setup.length_mm);
      g.frame.d.push_back(f.diameter.empty() ? setup.grain_diameter_mm : f.diameter[i] * setup.length_mm);
      if (f.has_velocity()) {
        g.vx.push_back(f.vx[i] * speed);
        g.vy.push_back(setup.dimension == 2 ? 0.0 : (up_z ? f.vy[i] : f.vz[i]) * speed);
        g.vz.push_back((up_z ? f.vz[i] : f.vy[i]) * speed);
      }
    }
    out.push_back(std::move(g));
  }
  return out;
}

Output analyze_dump(const std::vector<interop::DumpFrame>& dump_frames, const DumpSetup& setup) {
  const std::vector<DumpGrains> frames = dump_grains(dump_frames, setup);
  if (frames.empty()) throw std::invalid_argument("the dump holds no frame");
  double grain_d = setup.grain_diameter_mm;
  if (std::isnan(grain_d)) {
    grain_d = 0.0;
    for (double d : frames.front().frame.d) grain_d = std::max(grain_d, d);
    if (!(grain_d > 0.0)) throw std::invalid_argument("the first frame holds no grain with a positive diameter");
  }
  // The vibrated part: frames at t >= 0 (from --start-step on).
  std::vector<DumpGrains> run;
  for (const auto& f : frames) {
    if (f.frame.t_s >= -1e-12) run.push_back(f);
  }
  if (run.size() < 2) {
    throw std::invalid_argument("the dump has " + std::to_string(run.size()) + " frame(s) from --start-step = " +
                                std::to_string(setup.start_step) + " on; the analysis needs at least 2");
  }
  const double duration = run.back().frame.t_s;
  const double frame_interval = duration / static_cast<double>(run.size() - 1);
  const proto::JobSpec spec = spec_of(setup, grain_d, duration, 1.0 / frame_interval);
  const analysis::ProfileGrid grid =
      analysis::pile_profile_grid(setup.dimension == 2 ? analysis::Geometry::planar : analysis::Geometry::axisymmetric,
                                  setup.disk_radius_mm, grain_d);

  analysis::ProfileSeries series;
  series.grid = grid;
  for (const auto& f : run) {
    series.t_s.push_back(f.frame.t_s);
    series.h_mm.push_back(analysis::pile_profile(f.frame, grid, grain_d));
  }
  const std::vector<double> first_profile = analysis::pile_profile(frames.front().frame, grid, grain_d);
  const double repose = std::isnan(setup.repose_slope) ? analysis::repose_slope_of(grid, first_profile, setup.disk_radius_mm)
                                                       : setup.repose_slope;

  // Velocity profiles (SPEC §7.5) at the t_n of our own jobs.
  std::vector<analysis::VelocityProfile> profiles;
  std::string velocity_source = "none";
  const double window = velocity_window_s(spec);
  const double half_frame = 0.5 * frame_interval;
  for (double t_n : analysis::measurement_times(0.0, duration, window)) {
    const long a = nearest(run, t_n, half_frame);
    if (a < 0) continue;
    const long b = nearest(run, t_n + window, half_frame);
    const DumpGrains& fa = run[static_cast<std::size_t>(a)];
    analysis::GrainFrame later;
    std::vector<double> h_b;
    if (b > a) {
      later = run[static_cast<std::size_t>(b)].frame;
      h_b = series.h_mm[static_cast<std::size_t>(b)];
      velocity_source = "displacements";
    } else if (!fa.vx.empty()) {
      // The dump's instantaneous velocities: a frame a short tau later along them gives
      // displacement / tau = velocity exactly, at the positions of frame a.
      const double tau = 1e-6 * frame_interval;
      later = fa.frame;
      later.t_s = fa.frame.t_s + tau;
      for (std::size_t i = 0; i < later.x.size(); ++i) {
        later.x[i] += fa.vx[i] * tau, later.y[i] += fa.vy[i] * tau, later.z[i] += fa.vz[i] * tau;
      }
      h_b = series.h_mm[static_cast<std::size_t>(a)];
      if (velocity_source == "none") velocity_source = "velocities";
    } else {
      continue;
    }
    const auto h = analysis::mean_profile(series.h_mm[static_cast<std::size_t>(a)], h_b);
    for (double r : analysis_radii_mm(spec)) {
      profiles.push_back(analysis::velocity_profile(fa.frame, later, h, grid, r, spec.column_width_mm(), grain_d));
    }
  }

  const analysis::AnalysisResult analysis =
      analysis::analyze_simulation(series, profiles, analysis_options(spec, repose));
  Output out;
  proto::Result& r = out.result;
  r.set_grains_initial(frames.front().frame.id.size());
  r.set_grains_removed(frames.front().frame.id.size() - std::min(frames.front().frame.id.size(), run.back().frame.id.size()));
  r.set_repose_slope(repose);
  r.set_steps(dump_frames.back().step - dump_frames.front().step);
  r.set_simulated_s(frames.back().frame.t_s - frames.front().frame.t_s);
  RunSummary summary{true, 0.0, 0.0, nullptr};
  fill_outputs(spec, series, first_profile, analysis, summary, out);
  out.summary["source"] = "lammps-dump";
  out.summary["frames"] = run.size();
  out.summary["frame_interval_s"] = frame_interval;
  out.summary["grain_diameter_mm"] = grain_d;
  out.summary["velocity_profiles_from"] = velocity_source;
  out.summary.erase("removed_volume");
  out.summary.erase("settled");
  out.summary.erase("settle_time_s");
  return out;
}

}  // namespace pileflow::job
