#include "core/analysis/least_squares.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>

namespace pileflow::analysis {
namespace {

double weight(const std::vector<double>& sigma, std::size_t i) {
  return sigma.empty() ? 1.0 : 1.0 / (sigma[i] * sigma[i]);
}

struct Residuals {
  using Scalar = double;
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };

  const Model* model;
  const ParameterMap* to_model;
  const CurveData* data;
  int parameter_count;

  int inputs() const { return parameter_count; }
  int values() const { return static_cast<int>(data->x.size()); }

  int operator()(const Eigen::VectorXd& internal, Eigen::VectorXd& residual) const {
    const Eigen::VectorXd p = (*to_model)(internal);
    for (std::size_t i = 0; i < data->x.size(); ++i) {
      const double r = (data->y[i] - (*model)(p, data->x[i])) * std::sqrt(weight(data->sigma, i));
      residual[static_cast<Eigen::Index>(i)] = std::isfinite(r) ? r : 1e150;
    }
    return 0;
  }
};

}  // namespace

double r_squared(const std::vector<double>& y, const std::vector<double>& prediction) {
  double mean = 0.0;
  for (double v : y) mean += v;
  mean /= static_cast<double>(y.size());
  double ss_res = 0.0, ss_tot = 0.0;
  for (std::size_t i = 0; i < y.size(); ++i) {
    ss_res += (y[i] - prediction[i]) * (y[i] - prediction[i]);
    ss_tot += (y[i] - mean) * (y[i] - mean);
  }
  return ss_tot > 0.0 ? 1.0 - ss_res / ss_tot : std::numeric_limits<double>::quiet_NaN();
}

CurveFit fit_curve(const Model& model, const ParameterMap& to_model, const Eigen::VectorXd& start,
                   const CurveData& data) {
  const auto n = data.x.size();
  const auto k = static_cast<std::size_t>(start.size());
  if (n <= k) throw std::invalid_argument("fit_curve: needs more points than parameters");

  Residuals residuals{&model, &to_model, &data, static_cast<int>(k)};
  Eigen::NumericalDiff<Residuals, Eigen::Central> differentiated(residuals);
  Eigen::LevenbergMarquardt<Eigen::NumericalDiff<Residuals, Eigen::Central>> solver(differentiated);
  solver.parameters.xtol = 1e-12;
  solver.parameters.ftol = 1e-12;
  solver.parameters.maxfev = 4000;
  Eigen::VectorXd internal = start;
  const auto status = solver.minimize(internal);

  CurveFit fit;
  fit.parameters = to_model(internal);
  fit.dof = n - k;
  fit.converged = status == Eigen::LevenbergMarquardtSpace::RelativeReductionTooSmall ||
                  status == Eigen::LevenbergMarquardtSpace::RelativeErrorTooSmall ||
                  status == Eigen::LevenbergMarquardtSpace::RelativeErrorAndReductionTooSmall ||
                  status == Eigen::LevenbergMarquardtSpace::CosinusTooSmall ||
                  status == Eigen::LevenbergMarquardtSpace::FtolTooSmall ||
                  status == Eigen::LevenbergMarquardtSpace::XtolTooSmall ||
                  status == Eigen::LevenbergMarquardtSpace::GtolTooSmall;

  // Jacobian in the model's parameters at the optimum.
  Eigen::MatrixXd jacobian(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(k));
  std::vector<double> prediction(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double w = std::sqrt(weight(data.sigma, i));
    prediction[i] = model(fit.parameters, data.x[i]);
    fit.chi2 += std::pow((data.y[i] - prediction[i]) * w, 2);
    for (std::size_t j = 0; j < k; ++j) {
      const auto jj = static_cast<Eigen::Index>(j);
      const double h = 1e-6 * std::max(std::abs(fit.parameters[jj]), 1e-8);
      Eigen::VectorXd up = fit.parameters, down = fit.parameters;
      up[jj] += h;
      down[jj] -= h;
      jacobian(static_cast<Eigen::Index>(i), jj) = w * (model(up, data.x[i]) - model(down, data.x[i])) / (2.0 * h);
    }
  }
  const Eigen::MatrixXd normal = jacobian.transpose() * jacobian;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(normal);
  if (lu.isInvertible()) {
    fit.covariance = lu.inverse() * (fit.chi2 / static_cast<double>(fit.dof));
  } else {
    fit.covariance = Eigen::MatrixXd::Constant(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(k),
                                               std::numeric_limits<double>::quiet_NaN());
    fit.converged = false;
  }
  fit.r_squared = r_squared(data.y, prediction);
  return fit;
}

CurveFit fit_proportional(const std::vector<double>& g, const std::vector<double>& y,
                          const std::vector<double>& sigma) {
  const auto n = g.size();
  if (n < 2) throw std::invalid_argument("fit_proportional: needs at least two points");
  double sgy = 0.0, sgg = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    sgy += weight(sigma, i) * g[i] * y[i];
    sgg += weight(sigma, i) * g[i] * g[i];
  }
  CurveFit fit;
  fit.parameters = Eigen::VectorXd::Constant(1, sgy / sgg);
  fit.dof = n - 1;
  std::vector<double> prediction(n);
  for (std::size_t i = 0; i < n; ++i) {
    prediction[i] = fit.parameters[0] * g[i];
    fit.chi2 += weight(sigma, i) * (y[i] - prediction[i]) * (y[i] - prediction[i]);
  }
  fit.covariance = Eigen::MatrixXd::Constant(1, 1, fit.chi2 / static_cast<double>(fit.dof) / sgg);
  fit.r_squared = r_squared(y, prediction);
  fit.converged = sgg > 0.0;
  return fit;
}

CurveFit fit_proportional_huber(const std::vector<double>& g, const std::vector<double>& y,
                                const std::vector<double>& sigma, std::vector<double>& robust_weight,
                                double huber_k) {
  const auto n = g.size();
  if (n < 2) throw std::invalid_argument("fit_proportional_huber: needs at least two points");
  std::vector<double> x(n), z(n), ratio;
  for (std::size_t i = 0; i < n; ++i) {
    const double s = sigma.empty() ? 1.0 : sigma[i];
    x[i] = g[i] / s, z[i] = y[i] / s;
    if (g[i] != 0.0) ratio.push_back(y[i] / g[i]);
  }
  double a = ratio.empty() ? 0.0 : median(ratio), scale = 0.0;
  robust_weight.assign(n, 1.0);
  std::vector<double> u(n);
  const auto residuals = [&] {
    std::vector<double> magnitude(n);
    for (std::size_t i = 0; i < n; ++i) u[i] = z[i] - a * x[i], magnitude[i] = std::abs(u[i]);
    scale = 1.4826 * median(magnitude);
  };
  bool converged = false;
  for (int iteration = 0; iteration < 200 && !converged; ++iteration) {
    residuals();
    double sxz = 0.0, sxx = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      robust_weight[i] = scale > 0.0 && std::abs(u[i]) > huber_k * scale ? huber_k * scale / std::abs(u[i]) : 1.0;
      sxz += robust_weight[i] * x[i] * z[i];
      sxx += robust_weight[i] * x[i] * x[i];
    }
    if (!(sxx > 0.0)) break;
    const double next = sxz / sxx;
    converged = std::abs(next - a) <= 1e-12 * std::max(std::abs(next), 1e-300);
    a = next;
  }
  residuals();
  CurveFit fit;
  fit.parameters = Eigen::VectorXd::Constant(1, a);
  fit.dof = n - 1;
  double psi2 = 0.0, core = 0.0, sxx = 0.0;
  std::vector<double> prediction(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = scale > 0.0 ? u[i] / scale : 0.0;
    const double psi = std::clamp(t, -huber_k, huber_k);
    psi2 += psi * psi;
    core += std::abs(t) <= huber_k ? 1.0 : 0.0;
    sxx += x[i] * x[i];
    robust_weight[i] = std::abs(t) > huber_k ? huber_k / std::abs(t) : 1.0;
    fit.chi2 += u[i] * u[i];
    prediction[i] = a * g[i];
  }
  const double nn = static_cast<double>(n), m = core / nn;
  const double k_factor = m > 0.0 ? 1.0 + (1.0 - m) / (nn * m) : std::numeric_limits<double>::infinity();
  const double variance = m > 0.0 ? k_factor * k_factor * scale * scale * (psi2 / (nn - 1.0)) / (m * m) / sxx
                                  : std::numeric_limits<double>::quiet_NaN();
  fit.covariance = Eigen::MatrixXd::Constant(1, 1, variance);
  fit.r_squared = r_squared(y, prediction);
  fit.converged = converged && sxx > 0.0;
  return fit;
}

double median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const std::size_t m = values.size() / 2;
  return values.size() % 2 == 1 ? values[m] : 0.5 * (values[m - 1] + values[m]);
}

}  // namespace pileflow::analysis
