#pragma once
// Weighted least squares used by the fits: a Levenberg–Marquardt curve fit (Eigen) and
// the closed-form fit of y = a g(x) through the origin.
#include <cstddef>
#include <functional>
#include <vector>

#include <Eigen/Dense>

namespace pileflow::analysis {

struct CurveData {
  std::vector<double> x, y;
  std::vector<double> sigma;  // empty: unweighted; otherwise relative weights 1/sigma²
};

struct CurveFit {
  Eigen::VectorXd parameters;
  // Covariance scaled by chi²/dof: the sigmas fix the relative weights and the residuals
  // fix the scale, so a wrong overall noise level does not make the errors lie.
  Eigen::MatrixXd covariance;
  double chi2 = 0.0;       // weighted sum of squared residuals
  std::size_t dof = 0;
  double r_squared = 0.0;  // 1 - SS_res / SS_tot (unweighted, about the mean of y)
  bool converged = false;
};

using Model = std::function<double(const Eigen::VectorXd& parameters, double x)>;
// Internal (unconstrained) parameters -> the model's parameters; lets a fit keep e.g.
// mu above the steepest admitted slope.
using ParameterMap = std::function<Eigen::VectorXd(const Eigen::VectorXd& internal)>;

// Minimises sum ((y - model(p, x)) / sigma)² over internal parameters from `start`, with
// p = to_model(internal). The covariance is that of the model's parameters, from the
// Jacobian in those parameters at the optimum (central differences).
CurveFit fit_curve(const Model& model, const ParameterMap& to_model, const Eigen::VectorXd& start,
                   const CurveData& data);

// y = a g through the origin: a = Σ w g y / Σ w g², se² = (chi²/dof) / Σ w g².
CurveFit fit_proportional(const std::vector<double>& g, const std::vector<double>& y,
                          const std::vector<double>& sigma);

// y = a g through the origin with the Huber loss (k = huber_k robust standard deviations)
// by iteratively reweighted least squares, from the median of y/g. The residuals
// u = (y - a g)/sigma are scaled by s = 1.4826 median |u| each iteration, so sigma sets only
// the relative weights (empty: all equal). Covariance: Huber's (1981, eq. 7.10)
// K² s² [Σ ψ(u/s)² / (n - 1)] / [mean ψ'(u/s)]² / Σ (g/sigma)², K = 1 + (1 - m)/(n m),
// m = mean ψ'. chi2 is Σ u², r_squared unweighted. `robust_weight` gets the final
// Huber weights min(1, k s / |u|).
CurveFit fit_proportional_huber(const std::vector<double>& g, const std::vector<double>& y,
                                const std::vector<double>& sigma, std::vector<double>& robust_weight,
                                double huber_k = 1.345);

// Goodness of fit of finished predictions (for R² and chi²).
double r_squared(const std::vector<double>& y, const std::vector<double>& prediction);

// The median (the mean of the two middle values for an even count); NaN when empty.
double median(std::vector<double> values);

}  // namespace pileflow::analysis
