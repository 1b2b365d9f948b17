#include "core/analysis/simulation.h"

#include <cmath>

namespace pileflow::analysis {

AnalysisResult analyze_simulation(const ProfileSeries& series,
                                  const std::vector<VelocityProfile>& velocity_profiles,
                                  const SimulationOptions& options) {
  AnalysisResult result;
  result.velocity_profiles = velocity_profiles;
  if (series.t_s.size() >= 2) {
    const auto times = measurement_times(series.t_s.front(), series.t_s.back(), options.flux_window_s);
    result.measurements = measure_transport(series, times, options.radii_mm, options.slope_half_window_mm,
                                            options.flux_window_s);
  }
  const double half_frame = series.t_s.size() >= 2
                                ? 0.5 * (series.t_s.back() - series.t_s.front()) / static_cast<double>(series.t_s.size() - 1)
                                : 1e-9;
  for (auto& row : result.measurements) {
    for (const auto& profile : velocity_profiles) {
      if (std::abs(profile.r_mm - row.r_mm) > 1e-6 || std::abs(profile.t_a_s - row.t_s) > half_frame) continue;
      const SurfaceFlow flow = fit_exponential(profile, options.grain_d_mm);
      if (flow.ok) {
        row.v_t0_mm_s = flow.v_t0_mm_s;
        row.v_t0_err_mm_s = flow.v_t0_err_mm_s;
        row.h_s_mm = flow.h_s_mm;
        row.h_s_err_mm = flow.h_s_err_mm;
      }
      break;
    }
  }
  FitOptions fit;
  fit.v_vib_mm_s = options.v_vib_mm_s;
  fit.repose_slope = options.repose_slope;
  fit.min_h_mm = options.min_h_grains * options.grain_d_mm;
  fit.reference_slope = options.reference_slope;
  fit.surface_mu_from_bulk_fit = true;
  result.fits = fit_measurements(result.measurements, fit);
  return result;
}

}  // namespace pileflow::analysis
