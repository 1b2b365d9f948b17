#pragma once
// The fits of SPEC §8: the NDT law for v_bar (c, mu free; mu fixed), the same law for the
// surface velocity (c_0), the fluidised layer h_s/h = a s, and the consistency check.
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "core/analysis/fit_result.h"

namespace pileflow::analysis {

// One point of a transport fit: slope s, thickness h and a velocity (v_bar or v_t0).
struct TransportPoint {
  double slope = 0.0;
  double h_mm = 0.0;
  double velocity_mm_s = 0.0;
  double velocity_err_mm_s = std::numeric_limits<double>::quiet_NaN();  // used by ndt_surface
  std::string refusal{};  // non-empty: refused upstream (a pattern match), with this reason
  int group = -1;  // points of one group (one analysis radius) share systematic errors; -1: none
  // Lowest h in the window the slope was fitted over; NaN: not known (no test).
  double slope_window_lowest_h_mm = std::numeric_limits<double>::quiet_NaN();
};

struct NdtFitOptions {
  double v_vib_mm_s = 0.0;  // A 2 pi f
  // Thinner points are refused as "too thin"; points whose slope window holds pile thinner
  // than this are refused as "slope window reaches thin pile" (docs/analysis.md).
  double min_h_mm = 0.0;
  // Slope at which the model's value is reported; NaN: the median admitted slope.
  double reference_slope = std::numeric_limits<double>::quiet_NaN();
};

// Why a transport fit refuses this point, or nullopt when it admits it: an upstream
// refusal, a non-finite value, h below min_h_mm (or not positive), a slope window reaching
// thinner pile, a slope <= 0, or (mu finite) a slope >= mu. Every transport fit and the
// study's pooled fits (study.h) admit points by this one rule.
std::optional<Refusal> refusal_of(const TransportPoint& p, double min_h_mm, double mu);

// SPEC §8: v = (c v_vib / mu²) s / (1 - (s/mu)²).
double ndt_velocity(double c, double mu, double v_vib_mm_s, double slope);

// c and mu free ("ndt_bulk"). mu is kept above the steepest admitted slope (the model has
// its pole at s = mu), so every point with a finite positive slope is admitted and the
// admitted range [slope_min, slope_max] bounds mu from below; it is reported with it.
// When the solver fails or mu runs onto that bound, ok is false and the values are NaN.
FitResult fit_ndt_free(const std::vector<TransportPoint>& points, const NdtFitOptions& options);

// c free with mu fixed (to the repose slope, or to a bulk fit's mu): points with s >= mu
// are refused. `fit_name` / `parameter_name`: ("ndt_bulk_mu_fixed", "c") for v_bar,
// ("ndt_surface", "c0") for the surface velocity.
FitResult fit_ndt_mu_fixed(const std::vector<TransportPoint>& points, double mu,
                           const NdtFitOptions& options, const std::string& fit_name = "ndt_bulk_mu_fixed",
                           const std::string& parameter_name = "c");

// The surface law: c0 with mu fixed (SPEC §8, "with mu from the bulk fit"). Weighted by
// 1/velocity_err² when every admitted point has a finite positive error (unweighted
// otherwise), with the Huber loss (fit_proportional_huber), so that one wild surface
// velocity cannot drag c0; the final weights are in robust_weight. Points carrying an
// upstream refusal are refused as surface_match_refused. When the used points fall in 3 or
// more groups, the standard error is the larger of Huber's and the delete-one-group
// jackknife's ((G-1)/G Σ (c0_(-g) - mean)²), which counts errors shared within a group
// (a radius whose slope window sees the pile's curvature) once per group, not per point.
FitResult fit_ndt_surface(const std::vector<TransportPoint>& surface_points, double mu,
                          const NdtFitOptions& options);

// One point of the layer fit.
struct LayerPoint {
  double slope = 0.0;
  double h_mm = 0.0;
  double h_s_mm = 0.0;
};

// h_s / h = a s through the origin ("layer", parameter a).
FitResult fit_layer(const std::vector<LayerPoint>& points);

// SPEC §8: v_bar_pred = v_t0 a s (1 - exp(-1 / (a s))).
double v_bar_predicted(double v_t0_mm_s, double a, double slope);

}  // namespace pileflow::analysis
