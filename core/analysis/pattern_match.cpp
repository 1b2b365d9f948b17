#include "core/analysis/pattern_match.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Dense>

#include "core/analysis/profile_ops.h"

namespace pileflow::analysis {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// Grid indices [first, last] of the window around r (may lie outside the grid).
struct Window {
  long first = 0, last = -1;
};
Window window_of(const ProfileGrid& grid, double r_mm, double half_window_mm) {
  const double lo = (r_mm - half_window_mm - grid.r0_mm) / grid.pitch_mm;
  const double hi = (r_mm + half_window_mm - grid.r0_mm) / grid.pitch_mm;
  return {static_cast<long>(std::ceil(lo - 1e-9)), static_cast<long>(std::floor(hi + 1e-9))};
}

// The window's values minus their least-squares line or parabola; NaN stays NaN.
std::vector<double> detrended(const std::vector<double>& h, long first, long last, Detrend detrend) {
  const long n = last - first + 1;
  int terms = 2;
  switch (detrend) {
    case Detrend::linear: terms = 2; break;
    case Detrend::quadratic: terms = 3; break;
  }
  const double centre = 0.5 * static_cast<double>(n - 1);
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(terms, terms);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(terms);
  Eigen::VectorXd basis(terms);
  const auto fill_basis = [&](long k) {
    const double u = (static_cast<double>(k) - centre) / std::max(1.0, centre);
    basis[0] = 1.0;
    basis[1] = u;
    if (terms == 3) basis[2] = u * u;
  };
  long finite = 0;
  for (long k = 0; k < n; ++k) {
    const double v = h[static_cast<std::size_t>(first + k)];
    if (!std::isfinite(v)) continue;
    fill_basis(k);
    normal += basis * basis.transpose();
    rhs += basis * v;
    ++finite;
  }
  std::vector<double> out(static_cast<std::size_t>(n), nan);
  if (finite <= terms) return out;
  const Eigen::VectorXd coefficients = normal.ldlt().solve(rhs);
  for (long k = 0; k < n; ++k) {
    const double v = h[static_cast<std::size_t>(first + k)];
    if (!std::isfinite(v)) continue;
    fill_basis(k);
    out[static_cast<std::size_t>(k)] = v - basis.dot(coefficients);
  }
  return out;
}

double correlation(const std::vector<double>& first_detrended, const std::vector<double>& h_later,
                   long first, long last, long shift, Detrend detrend) {
  const std::vector<double> later = detrended(h_later, first + shift, last + shift, detrend);
  double cross = 0.0, norm = 0.0;
  for (std::size_t k = 0; k < first_detrended.size(); ++k) {
    if (!std::isfinite(first_detrended[k])) continue;
    norm += first_detrended[k] * first_detrended[k];
    if (std::isfinite(later[k])) cross += first_detrended[k] * later[k];
  }
  return norm > 0.0 ? cross / norm : nan;
}


double frame_interval(const std::vector<double>& t_s) {
  std::vector<double> steps;
  for (std::size_t i = 1; i < t_s.size(); ++i) steps.push_back(t_s[i] - t_s[i - 1]);
  if (steps.empty()) return nan;
  std::nth_element(steps.begin(), steps.begin() + static_cast<long>(steps.size() / 2), steps.end());
  return steps[steps.size() / 2];
}

}  // namespace

const char* to_string(Detrend detrend) {
  switch (detrend) {
    case Detrend::linear: return "linear";
    case Detrend::quadratic: return "quadratic";
  }
  return "unknown";
}

const char* to_string(WindowStatus status) {
  switch (status) {
    case WindowStatus::full: return "full";
    case WindowStatus::shrunk: return "shrunk";
    case WindowStatus::refused: return "refused";
  }
  return "unknown";
}

double study_dt0_s(double r_mm) { return std::max(0.0, 0.14 - 0.004 * r_mm); }

double pattern_correlation(const ProfileGrid& grid, const std::vector<double>& first,
                           const std::vector<double>& later, double r_mm, double half_window_mm,
                           long shift_pixels, Detrend detrend) {
  const Window w = window_of(grid, r_mm, half_window_mm);
  const long size = static_cast<long>(grid.size);
  if (w.first < 0 || w.last >= size || w.first + shift_pixels < 0 || w.last + shift_pixels >= size) {
    throw std::out_of_range("pattern_correlation: window or shift runs past the grid");
  }
  return correlation(detrended(first, w.first, w.last, detrend), later, w.first, w.last, shift_pixels, detrend);
}

PatternMatch match_surface(const ProfileSeries& series, std::size_t frame, double r_mm,
                           const PatternOptions& options) {
  const ProfileGrid& grid = series.grid;
  if (frame >= series.t_s.size()) throw std::out_of_range("match_surface: no such frame");
  PatternMatch out;
  out.r_mm = r_mm;
  out.t_s = series.t_s[frame];

  // Window + shift range must lie inside the data: shrink the half window, or refuse.
  const double room = std::min(r_mm - grid.r(0), grid.r(grid.size - 1) - r_mm) - options.max_shift_mm;
  out.half_window_mm = std::min(options.half_window_mm, room);
  if (out.half_window_mm < options.min_half_window_mm) {
    out.window = WindowStatus::refused;
    out.half_window_mm = std::max(0.0, out.half_window_mm);
    return out;
  }
  out.window = out.half_window_mm < options.half_window_mm ? WindowStatus::shrunk : WindowStatus::full;

  const Window w = window_of(grid, r_mm, out.half_window_mm);
  const auto max_shift = static_cast<long>(std::floor(options.max_shift_mm / grid.pitch_mm + 1e-9));
  const std::vector<double> first = detrended(series.h_mm[frame], w.first, w.last, options.detrend);
  const double interval = frame_interval(series.t_s);

  double weighted = 0.0, weights = 0.0;
  for (std::size_t i = 1; i <= options.intervals && std::isfinite(interval); ++i) {
    const double target = series.t_s[frame] + options.dt0_s + static_cast<double>(i) * interval;
    const std::size_t later = nearest_frame(series.t_s, target);
    if (later <= frame || std::abs(series.t_s[later] - target) > 0.5 * interval) continue;
    PatternInterval match;
    match.dt_s = series.t_s[later] - series.t_s[frame];

    std::vector<double> f(static_cast<std::size_t>(2 * max_shift + 1));
    for (long s = -max_shift; s <= max_shift; ++s) {
      f[static_cast<std::size_t>(s + max_shift)] =
          correlation(first, series.h_mm[later], w.first, w.last, s, options.detrend);
    }
    std::size_t best = 0;
    for (std::size_t k = 1; k < f.size(); ++k) {
      if (std::isfinite(f[k]) && (!std::isfinite(f[best]) || f[k] > f[best])) best = k;
    }
    if (std::isfinite(f[best])) {
      double offset = 0.0, peak = f[best];
      const bool bracketed = best > 0 && best + 1 < f.size();
      if (bracketed) {
        const double left = f[best - 1], right = f[best + 1];
        if (left > 0.0 && right > 0.0) {
          // Gaussian through the three points (a parabola in log f): exact for the
          // Gaussian-like peak of a rough profile's correlation, where a parabola in f
          // pulls the estimate toward whole pixels.
          const double ll = std::log(left), lp = std::log(peak), lr = std::log(right);
          const double curvature = ll - 2.0 * lp + lr;
          if (curvature < 0.0) {
            offset = 0.5 * (ll - lr) / curvature;
            peak = std::exp(lp - 0.25 * (ll - lr) * offset);
          }
        } else {
          const double curvature = left - 2.0 * peak + right;
          if (curvature < 0.0) {
            offset = 0.5 * (left - right) / curvature;
            peak -= 0.25 * (left - right) * offset;
          }
        }
      }
      match.shift_mm = (static_cast<double>(best) - static_cast<double>(max_shift) + offset) * grid.pitch_mm;
      match.correlation = peak;
      match.kept = bracketed && peak > options.threshold;
    }
    if (match.kept) {
      const double weight = match.correlation * match.correlation;
      weighted += weight * match.shift_mm / match.dt_s;
      weights += weight;
      ++out.kept;
    }
    out.intervals.push_back(match);
  }
  if (weights > 0.0) out.velocity_mm_s = weighted / weights;
  return out;
}

}  // namespace pileflow::analysis
