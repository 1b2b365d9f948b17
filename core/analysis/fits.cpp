#include "core/analysis/fits.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/analysis/least_squares.h"

namespace pileflow::analysis {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// Sorts points into used and refused; mu = NaN skips the s >= mu test.
void admit(const std::vector<TransportPoint>& points, double min_h_mm, double mu, FitResult& fit) {
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (const auto reason = refusal_of(points[i], min_h_mm, mu)) {
      fit.refused.push_back({i, *reason, *reason == Refusal::surface_match_refused ? points[i].refusal : ""});
    } else {
      fit.used.push_back(i);
    }
  }
}

void slope_range(const std::vector<TransportPoint>& points, FitResult& fit, double reference) {
  std::vector<double> slopes;
  for (auto i : fit.used) slopes.push_back(points[i].slope);
  if (slopes.empty()) return;
  fit.slope_min = *std::min_element(slopes.begin(), slopes.end());
  fit.slope_max = *std::max_element(slopes.begin(), slopes.end());
  fit.reference_slope = std::isfinite(reference) ? reference : median(slopes);
}

}  // namespace

std::optional<Refusal> refusal_of(const TransportPoint& p, double min_h_mm, double mu) {
  if (!p.refusal.empty()) return Refusal::surface_match_refused;
  if (!std::isfinite(p.slope) || !std::isfinite(p.h_mm) || !std::isfinite(p.velocity_mm_s)) return Refusal::non_finite;
  if (p.h_mm < min_h_mm || !(p.h_mm > 0.0)) return Refusal::too_thin;
  if (p.slope_window_lowest_h_mm < min_h_mm) return Refusal::thin_slope_window;
  if (!(p.slope > 0.0)) return Refusal::non_positive_slope;
  if (std::isfinite(mu) && p.slope >= mu) return Refusal::slope_at_or_above_mu;
  return std::nullopt;
}

double ndt_velocity(double c, double mu, double v_vib_mm_s, double slope) {
  const double ratio = slope / mu;
  return c * v_vib_mm_s / (mu * mu) * slope / (1.0 - ratio * ratio);
}

namespace {

FitResult mu_fixed(const std::vector<TransportPoint>& points, double mu, const NdtFitOptions& options,
                   const std::string& fit_name, const std::string& parameter_name, bool robust) {
  FitResult fit;
  fit.name = fit_name;
  fit.parameters = {{parameter_name, nan, nan}};
  fit.fixed = {{"mu", mu, nan}};
  if (!(mu > 0.0)) {
    fit.note = "mu must be positive to fix it";
    admit(points, options.min_h_mm, nan, fit);
    return fit;
  }
  admit(points, options.min_h_mm, mu, fit);
  slope_range(points, fit, options.reference_slope);
  if (fit.used.size() < 2) {
    fit.note = "fewer than 2 admitted points";
    return fit;
  }
  std::vector<double> g, y, sigma;
  bool weighted = true;
  for (auto i : fit.used) {
    g.push_back(ndt_velocity(1.0, mu, options.v_vib_mm_s, points[i].slope));
    y.push_back(points[i].velocity_mm_s);
    sigma.push_back(points[i].velocity_err_mm_s);
    weighted = weighted && std::isfinite(sigma.back()) && sigma.back() > 0.0;
  }
  if (!weighted) sigma.clear();
  CurveFit cf;
  if (robust) {
    cf = fit_proportional_huber(g, y, sigma, fit.robust_weight);
    fit.loss = "huber";
    std::vector<int> groups;
    for (auto i : fit.used) {
      if (points[i].group >= 0 && std::find(groups.begin(), groups.end(), points[i].group) == groups.end()) {
        groups.push_back(points[i].group);
      }
    }
    bool all_grouped = true;
    for (auto i : fit.used) all_grouped = all_grouped && points[i].group >= 0;
    if (groups.size() >= 3 && all_grouped) {
      std::vector<double> estimates;
      for (int left_out : groups) {
        std::vector<double> gg, yy, ss, unused;
        for (std::size_t k = 0; k < fit.used.size(); ++k) {
          if (points[fit.used[k]].group == left_out) continue;
          gg.push_back(g[k]), yy.push_back(y[k]);
          if (!sigma.empty()) ss.push_back(sigma[k]);
        }
        if (gg.size() >= 2) estimates.push_back(fit_proportional_huber(gg, yy, ss, unused).parameters[0]);
      }
      const double count = static_cast<double>(estimates.size());
      double mean = 0.0, squares = 0.0;
      for (double e : estimates) mean += e / count;
      for (double e : estimates) squares += (e - mean) * (e - mean);
      const double jackknife = (count - 1.0) / count * squares;
      if (estimates.size() >= 3 && jackknife > cf.covariance(0, 0)) cf.covariance(0, 0) = jackknife;
    }
  } else {
    cf = fit_proportional(g, y, {});
  }
  fit.parameters[0].value = cf.parameters[0];
  fit.parameters[0].std_error = std::sqrt(cf.covariance(0, 0));
  fit.chi2_per_dof = cf.chi2 / static_cast<double>(cf.dof);
  fit.r_squared = cf.r_squared;
  const double g_ref = ndt_velocity(1.0, mu, options.v_vib_mm_s, fit.reference_slope);
  fit.model_at_reference = cf.parameters[0] * g_ref;
  fit.model_at_reference_err = fit.parameters[0].std_error * std::abs(g_ref);
  fit.ok = cf.converged && std::isfinite(fit.parameters[0].std_error);
  fit.note = "mu fixed";
  if (robust) fit.note += weighted ? "; weighted by 1/v_err², Huber loss" : "; unweighted (a point lacks v_err), Huber loss";
  return fit;
}

}  // namespace

FitResult fit_ndt_mu_fixed(const std::vector<TransportPoint>& points, double mu,
                           const NdtFitOptions& options, const std::string& fit_name,
                           const std::string& parameter_name) {
  return mu_fixed(points, mu, options, fit_name, parameter_name, false);
}

FitResult fit_ndt_surface(const std::vector<TransportPoint>& surface_points, double mu,
                          const NdtFitOptions& options) {
  FitResult fit = mu_fixed(surface_points, mu, options, "ndt_surface", "c0", true);
  if (fit.ok) fit.note += "; the uncertainty of mu is not propagated into c0";
  return fit;
}

FitResult fit_ndt_free(const std::vector<TransportPoint>& points, const NdtFitOptions& options) {
  FitResult fit;
  fit.name = "ndt_bulk";
  fit.parameters = {{"c", nan, nan}, {"mu", nan, nan}};
  admit(points, options.min_h_mm, nan, fit);
  slope_range(points, fit, options.reference_slope);
  if (fit.used.size() < 3) {
    fit.note = "fewer than 3 admitted points";
    return fit;
  }
  CurveData data;
  for (auto i : fit.used) {
    data.x.push_back(points[i].slope);
    data.y.push_back(points[i].velocity_mm_s);
  }
  const double s_max = fit.slope_max;
  const double v_vib = options.v_vib_mm_s;

  // Start from the linearisation v s² = mu² v - (c v_vib) s (exact on noiseless data).
  Eigen::MatrixXd a(static_cast<Eigen::Index>(data.x.size()), 2);
  Eigen::VectorXd b(static_cast<Eigen::Index>(data.x.size()));
  for (std::size_t i = 0; i < data.x.size(); ++i) {
    const auto ii = static_cast<Eigen::Index>(i);
    a(ii, 0) = data.y[i];
    a(ii, 1) = -data.x[i];
    b[ii] = data.y[i] * data.x[i] * data.x[i];
  }
  const Eigen::Vector2d linear = a.colPivHouseholderQr().solve(b);
  double mu_start = linear[0] > s_max * s_max * 1.0001 ? std::sqrt(linear[0]) : 1.1 * s_max;
  double sgy = 0.0, sgg = 0.0;
  for (std::size_t i = 0; i < data.x.size(); ++i) {
    const double g = ndt_velocity(1.0, mu_start, v_vib, data.x[i]);
    sgy += g * data.y[i], sgg += g * g;
  }
  const double c_start = sgy / sgg;

  const Model model = [v_vib](const Eigen::VectorXd& p, double s) { return ndt_velocity(p[0], p[1], v_vib, s); };
  const ParameterMap to_model = [s_max](const Eigen::VectorXd& q) {
    return Eigen::Vector2d(q[0], s_max + std::exp(q[1])).eval();
  };
  const Eigen::Vector2d start(c_start, std::log(mu_start - s_max));
  const CurveFit cf = fit_curve(model, to_model, start, data);

  fit.parameters[0].value = cf.parameters[0];
  fit.parameters[1].value = cf.parameters[1];
  fit.parameters[0].std_error = std::sqrt(cf.covariance(0, 0));
  fit.parameters[1].std_error = std::sqrt(cf.covariance(1, 1));
  fit.correlation = cf.covariance(0, 1) / std::sqrt(cf.covariance(0, 0) * cf.covariance(1, 1));
  fit.chi2_per_dof = cf.chi2 / static_cast<double>(cf.dof);
  fit.r_squared = cf.r_squared;

  const double s_ref = fit.reference_slope;
  const double step_c = 1e-6 * std::abs(cf.parameters[0]) + 1e-12, step_mu = 1e-6 * cf.parameters[1];
  const double c = cf.parameters[0], mu = cf.parameters[1];
  const Eigen::Vector2d gradient(
      (ndt_velocity(c + step_c, mu, v_vib, s_ref) - ndt_velocity(c - step_c, mu, v_vib, s_ref)) / (2 * step_c),
      (ndt_velocity(c, mu + step_mu, v_vib, s_ref) - ndt_velocity(c, mu - step_mu, v_vib, s_ref)) / (2 * step_mu));
  fit.model_at_reference = ndt_velocity(c, mu, v_vib, s_ref);
  fit.model_at_reference_err = std::sqrt(gradient.dot(cf.covariance * gradient));

  const bool at_bound = mu - s_max < 1e-6 * s_max;
  fit.ok = cf.converged && !at_bound && std::isfinite(fit.parameters[1].std_error);
  if (at_bound) fit.note = "mu ran onto the steepest admitted slope: the data do not bound it";
  else if (!cf.converged) fit.note = "the solver did not converge";
  if (!fit.ok) {  // no number that looks like a result
    fit.note += " (last iterate c = " + std::to_string(c) + ", mu = " + std::to_string(mu) + ")";
    for (auto& p : fit.parameters) p.value = p.std_error = nan;
    fit.correlation = fit.model_at_reference = fit.model_at_reference_err = nan;
  }
  return fit;
}

FitResult fit_layer(const std::vector<LayerPoint>& points) {
  FitResult fit;
  fit.name = "layer";
  fit.parameters = {{"a", nan, nan}};
  std::vector<double> g, y;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const auto& p = points[i];
    if (!std::isfinite(p.slope) || !std::isfinite(p.h_mm) || !std::isfinite(p.h_s_mm)) {
      fit.refused.push_back({i, Refusal::non_finite});
    } else if (!(p.h_mm > 0.0)) {
      fit.refused.push_back({i, Refusal::too_thin});
    } else if (!(p.slope > 0.0)) {
      fit.refused.push_back({i, Refusal::non_positive_slope});
    } else {
      fit.used.push_back(i);
      g.push_back(p.slope);
      y.push_back(p.h_s_mm / p.h_mm);
    }
  }
  if (fit.used.size() < 2) {
    fit.note = "fewer than 2 admitted points";
    return fit;
  }
  fit.slope_min = *std::min_element(g.begin(), g.end());
  fit.slope_max = *std::max_element(g.begin(), g.end());
  fit.reference_slope = median(g);
  const CurveFit cf = fit_proportional(g, y, {});
  fit.parameters[0].value = cf.parameters[0];
  fit.parameters[0].std_error = std::sqrt(cf.covariance(0, 0));
  fit.chi2_per_dof = cf.chi2 / static_cast<double>(cf.dof);
  fit.r_squared = cf.r_squared;
  fit.model_at_reference = cf.parameters[0] * fit.reference_slope;
  fit.model_at_reference_err = fit.parameters[0].std_error * fit.reference_slope;
  fit.ok = cf.converged;
  return fit;
}

double v_bar_predicted(double v_t0_mm_s, double a, double slope) {
  const double ratio = a * slope;  // h_s / h
  return v_t0_mm_s * ratio * (1.0 - std::exp(-1.0 / ratio));
}

}  // namespace pileflow::analysis
