#include "core/analysis/laboratory.h"

#include <cmath>
#include <numbers>

#include "core/analysis/profile_ops.h"

namespace pileflow::analysis {

PatternOptions pattern_options_at(const LabProfiles& profiles, const LabOptions& options, double r_mm) {
  PatternOptions pattern = options.pattern;
  if (options.study_dt0) pattern.dt0_s = study_dt0_s(r_mm);
  if (profiles.header.disk_radius_mm > 0.0) pattern.disk_radius_mm = profiles.header.disk_radius_mm;
  pattern.min_layer_mm = options.min_layer_grains * profiles.header.grain_diameter_mm;
  return pattern;
}

LabAnalysis analyze_laboratory(const LabProfiles& profiles, const LabOptions& options) {
  const ProfileSeries& series = profiles.series;
  LabAnalysis lab;
  lab.v_vib_mm_s = profiles.header.amplitude_mm * 2.0 * std::numbers::pi * profiles.header.frequency_hz;
  lab.mu = profiles.header.repose_slope;

  const auto times = measurement_times(series.t_s.front(), series.t_s.back(), options.flux_window_s);
  auto& rows = lab.result.measurements;
  rows = measure_transport(series, times, options.radii_mm, options.slope_half_window_mm, options.flux_window_s);

  for (auto& row : rows) {
    const std::size_t frame = nearest_frame(series.t_s, row.t_s);
    PatternMatch match = match_surface(series, frame, row.r_mm, pattern_options_at(profiles, options, row.r_mm));
    judge_against_flux(match, row.q_mm2_s, row.v_bar_mm_s);
    row.v_t0_mm_s = match.velocity_mm_s;
    row.v_t0_err_mm_s = match.velocity_err_mm_s;
    if (match.refusal != MatchRefusal::none) row.v_t0_refusal = to_string(match.refusal);
    lab.pattern_matches.push_back(std::move(match));
  }

  FitOptions fit;
  fit.v_vib_mm_s = lab.v_vib_mm_s;
  fit.repose_slope = lab.mu;
  fit.min_h_mm = options.min_h_grains * profiles.header.grain_diameter_mm;
  fit.reference_slope = options.reference_slope;
  fit.surface_mu_from_bulk_fit = false;
  lab.result.fits = fit_measurements(rows, fit);

  const FitResult& c0 = lab.result.fits.ndt_surface;
  if (c0.used.size() < options.min_surface_points) {
    lab.warnings.push_back("only " + std::to_string(c0.used.size()) + " surface velocities entered the c0 fit (fewer than " +
                           std::to_string(options.min_surface_points) + "); see surface_velocity for the refusals");
  }
  const double value = c0.parameters[0].value, error = c0.parameters[0].std_error;
  if (!c0.ok) {
    lab.warnings.push_back("c0 could not be fitted: " + c0.note);
  } else if (!(error <= options.max_c0_relative_error * std::abs(value))) {
    lab.warnings.push_back("c0's standard error is " + std::to_string(static_cast<int>(std::round(100.0 * error / std::abs(value)))) +
                           " % of its value (above " + std::to_string(static_cast<int>(std::round(100.0 * options.max_c0_relative_error))) + " %)");
  }
  return lab;
}

}  // namespace pileflow::analysis
