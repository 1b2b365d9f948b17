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

// Goodness of fit of finished predictions (for R² and chi²).
double r_squared(const std::vector<double>& y, const std::vector<double>& prediction);

}  // namespace pileflow::analysis
