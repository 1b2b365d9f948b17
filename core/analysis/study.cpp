#include "core/analysis/study.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Dense>

#include "core/analysis/number_text.h"
#include "core/analysis/replicates.h"

namespace pileflow::analysis {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

bool admitted(const TransportPoint& p, double min_h_mm) { return !refusal_of(p, min_h_mm, nan); }

// s / (mu^2 - s^2): the law per unit c v_vib.
double shape(double mu, double s) { return s / (mu * mu - s * s); }

struct Profile {
  double rss = 0.0;
  std::vector<double> c;
};

// For one mu, each group's c is linear least squares; the residual sum of squares is the
// profile of the fit in mu.
Profile profile_at(double mu, const std::vector<std::vector<const TransportPoint*>>& points,
                   const std::vector<double>& v_vib) {
  Profile out;
  out.c.resize(points.size(), nan);
  for (std::size_t g = 0; g < points.size(); ++g) {
    double sgy = 0.0, sgg = 0.0;
    for (const TransportPoint* p : points[g]) {
      const double x = v_vib[g] * shape(mu, p->slope);
      sgy += x * p->velocity_mm_s, sgg += x * x;
    }
    out.c[g] = sgy / sgg;
    for (const TransportPoint* p : points[g]) {
      const double r = p->velocity_mm_s - out.c[g] * v_vib[g] * shape(mu, p->slope);
      out.rss += r * r;
    }
  }
  return out;
}

// A job resample of the groups (whole jobs with replacement, the same count per group).
std::vector<StudyGroup> resample(const std::vector<StudyGroup>& groups, std::mt19937_64& rng) {
  std::vector<StudyGroup> out = groups;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const std::size_t n = groups[g].jobs.size();
    std::uniform_int_distribution<std::size_t> pick(0, n - 1);
    for (std::size_t k = 0; k < n; ++k) out[g].jobs[k] = groups[g].jobs[pick(rng)];
  }
  return out;
}

double value_of(const FitResult& fit, const std::string& name) {
  const FittedParameter* p = fit.ok ? fit.parameter(name) : nullptr;
  return p ? p->value : nan;
}
double error_of(const FitResult& fit, const std::string& name) {
  const FittedParameter* p = fit.ok ? fit.parameter(name) : nullptr;
  return p ? p->std_error : nan;
}

void append_note(std::string& note, const std::string& more) {
  if (more.empty()) return;
  note += (note.empty() ? "" : "; ") + more;
}

// The table without bootstrap errors.
StudyTable point_estimates(const std::vector<StudyGroup>& groups, const StudyOptions& options) {
  StudyTable table;
  table.mu_mode = options.mu_mode;
  table.reference_slope = options.reference_slope;
  const double s_ref = options.reference_slope;

  // Each group's points, velocities scaled to the group's mean v_vib.
  std::vector<std::vector<TransportPoint>> bulk(groups.size()), surface(groups.size());
  std::vector<std::vector<LayerPoint>> layer(groups.size());
  std::vector<double> v_vib(groups.size(), nan), repose(groups.size(), nan);
  for (std::size_t g = 0; g < groups.size(); ++g) {
    double v_sum = 0.0, repose_sum = 0.0;
    std::size_t repose_n = 0;
    for (const JobPoints& job : groups[g].jobs) {
      v_sum += job.v_vib_mm_s;
      if (std::isfinite(job.repose_slope)) repose_sum += job.repose_slope, ++repose_n;
    }
    v_vib[g] = v_sum / static_cast<double>(groups[g].jobs.size());
    repose[g] = repose_n ? repose_sum / static_cast<double>(repose_n) : nan;
    for (const JobPoints& job : groups[g].jobs) {
      const double scale = v_vib[g] / job.v_vib_mm_s;
      for (TransportPoint p : job.bulk) {
        p.velocity_mm_s *= scale;
        bulk[g].push_back(p);
      }
      for (TransportPoint p : job.surface) {
        p.velocity_mm_s *= scale;
        p.velocity_err_mm_s *= scale;
        surface[g].push_back(p);
      }
      layer[g].insert(layer[g].end(), job.layer.begin(), job.layer.end());
    }
  }

  SharedMuFit shared;
  if (options.mu_mode == MuMode::pooled) {
    shared = fit_shared_mu(bulk, v_vib, options.min_h_mm);
    table.mu.value = shared.mu;
    table.mu.err = shared.mu_err;
    if (!shared.ok) table.note = "the shared-mu fit failed: " + shared.note;
  } else if (options.mu_mode == MuMode::fixed) {
    table.mu.value = options.mu_value;
  }

  for (std::size_t g = 0; g < groups.size(); ++g) {
    StudyRow row;
    row.key = groups[g].key;
    row.n_jobs = groups[g].jobs.size();
    row.v_vib_mm_s = v_vib[g];
    NdtFitOptions fit_options;
    fit_options.v_vib_mm_s = v_vib[g];
    fit_options.min_h_mm = options.min_h_mm;
    fit_options.reference_slope = s_ref;

    const FitResult free_fit = fit_ndt_free(bulk[g], fit_options);
    row.mu_free = {value_of(free_fit, "mu"), error_of(free_fit, "mu"), nan};
    row.c_mu_correlation = free_fit.ok ? free_fit.correlation : nan;
    if (!free_fit.ok) append_note(row.note, "free fit: " + free_fit.note);

    // c with the mode's mu.
    double c_mu_cov = 0.0;  // cov(c, mu) for v_bar_ref; mu without error in repose/fixed
    double mu_err = 0.0;
    if (options.mu_mode == MuMode::pooled) {
      row.mu = shared.mu;
      row.n_points = shared.points.empty() ? 0 : shared.points[g];
      if (shared.ok) {
        row.c = {shared.c[g], shared.c_err[g], nan};
        c_mu_cov = shared.c_mu_covariance[g];
        mu_err = shared.mu_err;
      }
    } else {
      row.mu = options.mu_mode == MuMode::repose ? repose[g] : options.mu_value;
      if (!std::isfinite(row.mu)) {
        append_note(row.note, "no repose slope among its jobs");
      } else {
        const FitResult fixed = fit_ndt_mu_fixed(bulk[g], row.mu, fit_options);
        row.n_points = fixed.used.size();
        row.c = {value_of(fixed, "c"), error_of(fixed, "c"), nan};
        if (!fixed.ok) {
          const bool all_steep = !bulk[g].empty() && std::all_of(bulk[g].begin(), bulk[g].end(), [&](const auto& p) {
            return !admitted(p, options.min_h_mm) || p.slope >= row.mu;
          });
          append_note(row.note, all_steep ? "c: no admissible point, every point has s >= mu = " + number_text(row.mu)
                                          : "c: " + fixed.note);
        }
      }
    }
    if (std::isfinite(row.mu)) {
      const FitResult c0 = fit_ndt_surface(surface[g], row.mu, fit_options);
      row.c0 = {value_of(c0, "c0"), error_of(c0, "c0"), nan};
      if (!c0.ok) append_note(row.note, "c0: " + c0.note);
    }
    const FitResult a = fit_layer(layer[g]);
    row.a = {value_of(a, "a"), error_of(a, "a"), nan};
    if (!a.ok) append_note(row.note, "a: " + a.note);

    // v_bar at the reference slope, with the delta method over (c, mu).
    if (std::isfinite(row.c.value) && s_ref < row.mu) {
      const double k = v_vib[g] * shape(row.mu, s_ref);
      row.v_bar_ref.value = row.c.value * k;
      const double d_mu = -row.c.value * v_vib[g] * s_ref * 2.0 * row.mu /
                          ((row.mu * row.mu - s_ref * s_ref) * (row.mu * row.mu - s_ref * s_ref));
      const double var = k * k * row.c.err * row.c.err + 2.0 * k * d_mu * c_mu_cov + d_mu * d_mu * mu_err * mu_err;
      row.v_bar_ref.err = std::sqrt(std::max(var, 0.0));
    } else if (std::isfinite(row.c.value)) {
      append_note(row.note, "v_bar_ref: the reference slope is at or above mu");
    }
    table.rows.push_back(row);
  }
  return table;
}

double sample_sd(const std::vector<double>& values) {
  const Spread s = spread(values);
  return s.n >= 10 ? s.sd : nan;  // fewer successful resamples: no error
}

}  // namespace

const char* to_string(MuMode mode) {
  switch (mode) {
    case MuMode::pooled: return "pooled";
    case MuMode::repose: return "repose";
    case MuMode::fixed: return "fixed";
  }
  return "?";
}

SharedMuFit fit_shared_mu(const std::vector<std::vector<TransportPoint>>& groups, const std::vector<double>& v_vib,
                          double min_h_mm) {
  SharedMuFit fit;
  std::vector<std::vector<const TransportPoint*>> points(groups.size());
  double s_max = 0.0;
  std::size_t n = 0;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    for (const TransportPoint& p : groups[g]) {
      if (!admitted(p, min_h_mm)) continue;
      points[g].push_back(&p);
      s_max = std::max(s_max, p.slope);
    }
    fit.points.push_back(points[g].size());
    n += points[g].size();
  }
  const std::size_t parameters = groups.size() + 1;
  for (std::size_t g = 0; g < groups.size(); ++g) {
    if (points[g].size() < 2) {
      fit.note = "group " + std::to_string(g + 1) + " has fewer than 2 admitted points";
      return fit;
    }
  }
  if (n < parameters + 2) {
    fit.note = "fewer admitted points than parameters + 2";
    return fit;
  }
  // mu = s_max + exp(u): a scan of the profile in u, then a golden-section refinement
  // around the best grid point. Its minimum on the lowest grid point (mu onto the
  // steepest slope) or on the highest (the curvature does not bound mu) is no fit.
  const double u_lo = std::log(1e-4 * s_max), u_hi = std::log(10.0);
  constexpr int grid = 160;
  std::vector<double> rss(grid + 1);
  int best = 0;
  for (int k = 0; k <= grid; ++k) {
    const double u = u_lo + (u_hi - u_lo) * k / grid;
    rss[static_cast<std::size_t>(k)] = profile_at(s_max + std::exp(u), points, v_vib).rss;
    if (rss[static_cast<std::size_t>(k)] < rss[static_cast<std::size_t>(best)]) best = k;
  }
  if (best == 0) {
    fit.note = "mu runs onto the steepest admitted slope " + std::to_string(s_max);
    return fit;
  }
  if (best == grid) {
    fit.note = "mu is not bounded by the points (the law is linear in s over their range)";
    return fit;
  }
  double a = u_lo + (u_hi - u_lo) * (best - 1) / grid, b = u_lo + (u_hi - u_lo) * (best + 1) / grid;
  const double ratio = (std::sqrt(5.0) - 1.0) / 2.0;
  double x1 = b - ratio * (b - a), x2 = a + ratio * (b - a);
  double f1 = profile_at(s_max + std::exp(x1), points, v_vib).rss, f2 = profile_at(s_max + std::exp(x2), points, v_vib).rss;
  for (int k = 0; k < 80 && b - a > 1e-12; ++k) {
    if (f1 < f2) {
      b = x2, x2 = x1, f2 = f1, x1 = b - ratio * (b - a);
      f1 = profile_at(s_max + std::exp(x1), points, v_vib).rss;
    } else {
      a = x1, x1 = x2, f1 = f2, x2 = a + ratio * (b - a);
      f2 = profile_at(s_max + std::exp(x2), points, v_vib).rss;
    }
  }
  fit.mu = s_max + std::exp(0.5 * (a + b));
  const Profile best_profile = profile_at(fit.mu, points, v_vib);
  fit.c = best_profile.c;

  // Covariance from the Jacobian in (c_1..c_G, mu), scaled by the residual variance.
  Eigen::MatrixXd jtj = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(parameters), static_cast<Eigen::Index>(parameters));
  const auto m = static_cast<Eigen::Index>(groups.size());
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const auto gi = static_cast<Eigen::Index>(g);
    for (const TransportPoint* p : points[g]) {
      const double s = p->slope, d = fit.mu * fit.mu - s * s;
      const double d_c = v_vib[g] * shape(fit.mu, s);
      const double d_mu = -fit.c[g] * v_vib[g] * s * 2.0 * fit.mu / (d * d);
      jtj(gi, gi) += d_c * d_c;
      jtj(gi, m) += d_c * d_mu;
      jtj(m, gi) += d_c * d_mu;
      jtj(m, m) += d_mu * d_mu;
    }
  }
  const double variance = best_profile.rss / static_cast<double>(n - parameters);
  const Eigen::MatrixXd covariance = variance * jtj.inverse();
  fit.mu_err = std::sqrt(covariance(m, m));
  for (std::size_t g = 0; g < groups.size(); ++g) {
    const auto gi = static_cast<Eigen::Index>(g);
    fit.c_err.push_back(std::sqrt(covariance(gi, gi)));
    fit.c_mu_covariance.push_back(covariance(gi, m));
  }
  fit.ok = std::isfinite(fit.mu_err);
  if (!fit.ok) fit.note = "the covariance is singular";
  return fit;
}

StudyTable study_table(const std::vector<StudyGroup>& groups_in, const StudyOptions& options) {
  std::vector<StudyGroup> groups;
  for (const StudyGroup& g : groups_in) {
    if (!g.jobs.empty()) groups.push_back(g);
  }
  if (groups.empty()) {
    StudyTable empty;
    empty.mu_mode = options.mu_mode;
    empty.reference_slope = options.reference_slope;
    empty.note = "no jobs selected: nothing to fit";
    return empty;
  }
  StudyTable table = point_estimates(groups, options);
  if (options.bootstrap_samples == 0) return table;

  // Bootstrap over jobs: every group's jobs resampled with replacement, the whole table
  // (the shared mu included) fitted again.
  std::mt19937_64 rng(options.seed);
  const std::size_t groups_n = groups.size();
  std::vector<std::vector<double>> c(groups_n), c0(groups_n), a(groups_n), v_ref(groups_n), mu_free(groups_n);
  std::vector<double> mu;
  for (std::size_t b = 0; b < options.bootstrap_samples; ++b) {
    const StudyTable again = point_estimates(resample(groups, rng), options);
    if (std::isfinite(again.mu.value) && options.mu_mode == MuMode::pooled) mu.push_back(again.mu.value);
    for (std::size_t g = 0; g < groups_n; ++g) {
      const StudyRow& r = again.rows[g];
      c[g].push_back(r.c.value), c0[g].push_back(r.c0.value), a[g].push_back(r.a.value);
      v_ref[g].push_back(r.v_bar_ref.value), mu_free[g].push_back(r.mu_free.value);
    }
  }
  bool any_replicated = false;
  for (std::size_t g = 0; g < groups_n; ++g) {
    StudyRow& row = table.rows[g];
    if (row.n_jobs < 2) {
      append_note(row.note, "one job: no bootstrap over jobs");
      continue;
    }
    any_replicated = true;
    row.c.err_bootstrap = sample_sd(c[g]);
    row.c0.err_bootstrap = sample_sd(c0[g]);
    row.a.err_bootstrap = sample_sd(a[g]);
    row.v_bar_ref.err_bootstrap = sample_sd(v_ref[g]);
    row.mu_free.err_bootstrap = sample_sd(mu_free[g]);
  }
  if (options.mu_mode == MuMode::pooled && any_replicated) table.mu.err_bootstrap = sample_sd(mu);
  return table;
}

}  // namespace pileflow::analysis
