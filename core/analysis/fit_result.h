#pragma once
// What every fit of SPEC §8 reports.
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace pileflow::analysis {

enum class Refusal {
  non_finite,         // a needed value is NaN or infinite
  too_thin,           // h (or the profile) too thin for the model
  // The slope window holds pile thinner than the same limit (the thinning edge of the pile,
  // the bare disk): there the least-squares line over r ± 5 mm is steeper than the slope at
  // r (docs/analysis.md, "Slope windows that reach thin pile").
  thin_slope_window,
  slope_at_or_above_mu,  // s >= mu: outside the NDT model's domain
  non_positive_slope,    // s <= 0: no downslope direction
  surface_match_refused,  // the pattern match for v_t0 was refused (detail: its MatchRefusal)
};
const char* to_string(Refusal reason);

struct RefusedPoint {
  std::size_t index = 0;  // into the points handed to the fit
  Refusal reason = Refusal::non_finite;
  std::string detail{};  // more about the reason, e.g. which pattern-matching criterion failed
};

struct FittedParameter {
  std::string name;
  double value = std::numeric_limits<double>::quiet_NaN();
  double std_error = std::numeric_limits<double>::quiet_NaN();
};

struct FitResult {
  std::string name;  // ndt_bulk, ndt_bulk_mu_fixed, ndt_surface, layer
  std::vector<FittedParameter> parameters;
  std::vector<FittedParameter> fixed;   // held values (mu of a mu-fixed fit), std_error NaN
  std::vector<std::size_t> used;        // indices of the points that entered
  std::vector<RefusedPoint> refused;
  double chi2_per_dof = std::numeric_limits<double>::quiet_NaN();  // residual variance when unweighted
  double r_squared = std::numeric_limits<double>::quiet_NaN();
  double correlation = std::numeric_limits<double>::quiet_NaN();   // between the first two parameters
  double slope_min = std::numeric_limits<double>::quiet_NaN();     // admitted slope range
  double slope_max = std::numeric_limits<double>::quiet_NaN();
  double reference_slope = std::numeric_limits<double>::quiet_NaN();
  double model_at_reference = std::numeric_limits<double>::quiet_NaN();
  double model_at_reference_err = std::numeric_limits<double>::quiet_NaN();
  // Robust fits (ndt_surface): each used point's final Huber weight (1: inside the
  // quadratic core, < 1: down-weighted), in the order of `used`. Empty for plain least squares.
  std::vector<double> robust_weight;
  std::string loss = "least squares";  // or "huber"
  bool ok = false;    // a value came out (enough points, the solver converged)
  std::string note;   // why not, or what was assumed

  const FittedParameter* parameter(const std::string& parameter_name) const;
};

}  // namespace pileflow::analysis
