#pragma once
// The whole analysis of one simulated run (SPEC §7–§8).
#include <vector>

#include "core/analysis/measurements.h"
#include "core/analysis/velocity_profile.h"

namespace pileflow::analysis {

struct SimulationOptions {
  Geometry geometry = Geometry::planar;
  std::vector<double> radii_mm;           // analysis radii
  double slope_half_window_mm = 5.0;
  double flux_window_s = 0.1;
  double v_vib_mm_s = 0.0;                // A 2 pi f
  double repose_slope = 0.0;              // measured on the settled pile
  double grain_d_mm = 0.5;
  double min_h_grains = 2.0;              // thinner points are refused by the NDT fits
  double reference_slope = not_available;  // NaN: median admitted slope
};

struct AnalysisResult {
  std::vector<MeasurementRow> measurements;
  std::vector<VelocityProfile> velocity_profiles;
  FitSet fits;
};

// `series` is the profile series recorded from t = 0 (end of the ramp); `velocity_profiles`
// those recorded with velocity_profile() at the measurement times and radii. Each row
// takes v_t0 and h_s from the profile recorded at its r whose t_a lies within half a
// frame interval of its t (fit_exponential; NaN when none or the fit is refused).
AnalysisResult analyze_simulation(const ProfileSeries& series,
                                  const std::vector<VelocityProfile>& velocity_profiles,
                                  const SimulationOptions& options);

}  // namespace pileflow::analysis
