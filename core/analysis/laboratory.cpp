#include "core/analysis/laboratory.h"

#include <cmath>
#include <numbers>

#include "core/analysis/profile_ops.h"

namespace pileflow::analysis {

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
    PatternOptions pattern = options.pattern;
    if (options.study_dt0) pattern.dt0_s = study_dt0_s(row.r_mm);
    PatternMatch match = match_surface(series, frame, row.r_mm, pattern);
    row.v_t0_mm_s = match.velocity_mm_s;
    lab.pattern_matches.push_back(std::move(match));
  }

  FitOptions fit;
  fit.v_vib_mm_s = lab.v_vib_mm_s;
  fit.repose_slope = lab.mu;
  fit.min_h_mm = options.min_h_grains * profiles.header.grain_diameter_mm;
  fit.reference_slope = options.reference_slope;
  fit.surface_mu_from_bulk_fit = false;
  lab.result.fits = fit_measurements(rows, fit);
  return lab;
}

}  // namespace pileflow::analysis
