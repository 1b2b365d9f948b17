#include "core/analysis/pattern_match.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Dense>

#include "core/analysis/least_squares.h"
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

namespace {

// The series' frame with NaN beyond the disk and, when `min_layer_mm` > 0, where the pile
// is thinner than that (the bare or nearly bare disk shows its own, unmoving texture).
std::vector<double> masked(const ProfileGrid& grid, const std::vector<double>& h, double disk_radius_mm,
                           double min_layer_mm) {
  std::vector<double> out = h;
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (grid.r(i) > disk_radius_mm + 1e-9 || (min_layer_mm > 0.0 && out[i] < min_layer_mm)) out[i] = nan;
  }
  return out;
}

double nan_fraction(const std::vector<double>& h, long first, long last) {
  long missing = 0;
  for (long k = first; k <= last; ++k) missing += !std::isfinite(h[static_cast<std::size_t>(k)]);
  return static_cast<double>(missing) / static_cast<double>(last - first + 1);
}

// Highest f outside the peak's lobe, over the peak: the lobe runs from `best` outward while
// f stays above half the peak or keeps falling. NaN entries end nothing and count for nothing.
double second_peak_ratio(const std::vector<double>& f, std::size_t best) {
  const double peak = f[best];
  const auto in_lobe = [&](std::size_t inner, std::size_t outer) {
    return !std::isfinite(f[outer]) || f[outer] > 0.5 * peak || f[outer] < f[inner];
  };
  std::size_t lo = best, hi = best;
  while (lo > 0 && in_lobe(lo, lo - 1)) --lo;
  while (hi + 1 < f.size() && in_lobe(hi, hi + 1)) ++hi;
  double second = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < f.size(); ++k) {
    if ((k < lo || k > hi) && std::isfinite(f[k])) second = std::max(second, f[k]);
  }
  return std::isfinite(second) ? second / peak : 0.0;
}

}  // namespace

const char* to_string(MatchRefusal reason) {
  switch (reason) {
    case MatchRefusal::none: return "none";
    case MatchRefusal::no_correlation: return "no correlation";
    case MatchRefusal::too_many_dropouts: return "too many dropouts";
    case MatchRefusal::at_search_edge: return "at search edge";
    case MatchRefusal::below_threshold: return "below threshold";
    case MatchRefusal::peak_not_distinct: return "peak not distinct";
    case MatchRefusal::inconsistent: return "inconsistent";
    case MatchRefusal::window_clipped: return "window clipped";
    case MatchRefusal::too_few_intervals: return "too few intervals";
    case MatchRefusal::below_pixel: return "displacement below one pixel";
    case MatchRefusal::not_moving: return "not moving";
    case MatchRefusal::against_flux: return "against flux";
    case MatchRefusal::slower_than_bulk: return "slower than v_bar";
  }
  return "unknown";
}

PatternMatch match_surface(const ProfileSeries& series, std::size_t frame, double r_mm,
                           const PatternOptions& options) {
  const ProfileGrid& grid = series.grid;
  if (frame >= series.t_s.size()) throw std::out_of_range("match_surface: no such frame");
  PatternMatch out;
  out.r_mm = r_mm;
  out.t_s = series.t_s[frame];

  // Window + shift range must lie inside the data: shrink the half window, or refuse.
  const double data_end = std::min(grid.r(grid.size - 1), options.disk_radius_mm);
  const double room = std::min(r_mm - grid.r(0), data_end - r_mm) - options.max_shift_mm;
  out.half_window_mm = std::min(options.half_window_mm, room);
  if (out.half_window_mm < options.min_half_window_mm) {
    out.window = WindowStatus::refused;
    out.refusal = MatchRefusal::window_clipped;
    out.half_window_mm = std::max(0.0, out.half_window_mm);
    return out;
  }
  out.window = out.half_window_mm < options.half_window_mm ? WindowStatus::shrunk : WindowStatus::full;

  const Window w = window_of(grid, r_mm, out.half_window_mm);
  const Window nominal = window_of(grid, r_mm, options.half_window_mm);
  const auto max_shift = static_cast<long>(std::floor(options.max_shift_mm / grid.pitch_mm + 1e-9));
  const std::vector<double> first_masked =
      masked(grid, series.h_mm[frame], options.disk_radius_mm, options.min_layer_mm);
  long usable = 0;
  for (long k = w.first; k <= w.last; ++k) usable += std::isfinite(first_masked[static_cast<std::size_t>(k)]);
  out.usable_fraction = static_cast<double>(usable) / static_cast<double>(nominal.last - nominal.first + 1);
  if (out.usable_fraction < options.min_window_fraction) {
    out.refusal = MatchRefusal::window_clipped;
    return out;
  }
  const std::vector<double> first = detrended(first_masked, w.first, w.last, options.detrend);
  const double first_dropouts = nan_fraction(series.h_mm[frame], w.first, w.last);
  const double interval = frame_interval(series.t_s);

  for (std::size_t i = 1; i <= options.intervals && std::isfinite(interval); ++i) {
    const double target = series.t_s[frame] + options.dt0_s + static_cast<double>(i) * interval;
    const std::size_t later = nearest_frame(series.t_s, target);
    if (later <= frame || std::abs(series.t_s[later] - target) > 0.5 * interval) continue;
    PatternInterval match;
    match.dt_s = series.t_s[later] - series.t_s[frame];
    match.dropout_fraction = std::max(first_dropouts, nan_fraction(series.h_mm[later], w.first, w.last));
    const std::vector<double> later_masked = masked(grid, series.h_mm[later], options.disk_radius_mm, 0.0);

    std::vector<double> f(static_cast<std::size_t>(2 * max_shift + 1));
    for (long s = -max_shift; s <= max_shift; ++s) {
      f[static_cast<std::size_t>(s + max_shift)] =
          correlation(first, later_masked, w.first, w.last, s, options.detrend);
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
      const long best_shift = static_cast<long>(best) - max_shift;
      match.shift_mm = (static_cast<double>(best_shift) + offset) * grid.pitch_mm;
      match.correlation = peak;
      match.second_peak_ratio = f[best] > 0.0 ? second_peak_ratio(f, best) : 1.0;
      if (match.dropout_fraction > options.max_dropout_fraction) match.refusal = MatchRefusal::too_many_dropouts;
      else if (std::abs(best_shift) > max_shift - options.edge_margin_px) match.refusal = MatchRefusal::at_search_edge;
      else if (!(peak > options.threshold)) match.refusal = MatchRefusal::below_threshold;
      else if (match.second_peak_ratio >= options.max_second_peak_ratio) match.refusal = MatchRefusal::peak_not_distinct;
      else match.refusal = MatchRefusal::none;
    }
    out.intervals.push_back(match);
  }

  // Consistency over the intervals that passed: each must agree with their median velocity.
  std::vector<double> velocities;
  for (const auto& m : out.intervals) {
    if (m.refusal == MatchRefusal::none) velocities.push_back(m.shift_mm / m.dt_s);
  }
  if (!velocities.empty()) {
    const double median_velocity = median(velocities);
    for (auto& m : out.intervals) {
      if (m.refusal != MatchRefusal::none) continue;
      const double expected = median_velocity * m.dt_s;
      const double tolerance =
          std::max(options.consistency_px * grid.pitch_mm, options.consistency_fraction * std::abs(expected));
      if (std::abs(m.shift_mm - expected) > tolerance) m.refusal = MatchRefusal::inconsistent;
    }
  }

  double weighted = 0.0, weights = 0.0, sum = 0.0, squares = 0.0, dt_sum = 0.0, longest_dt = 0.0;
  for (auto& m : out.intervals) {
    m.kept = m.refusal == MatchRefusal::none;
    if (!m.kept) continue;
    const double weight = m.correlation * m.correlation, v = m.shift_mm / m.dt_s;
    weighted += weight * v;
    weights += weight;
    sum += v;
    squares += v * v;
    dt_sum += m.dt_s;
    longest_dt = std::max(longest_dt, m.dt_s);
    ++out.kept;
  }
  if (out.kept < std::max<std::size_t>(1, options.min_intervals)) {
    out.refusal = MatchRefusal::too_few_intervals;
    return out;
  }
  const double n = static_cast<double>(out.kept);
  const double mean = sum / n;
  const double spread = out.kept > 1 ? std::sqrt(std::max(0.0, squares - n * mean * mean) / (n - 1.0)) : 0.0;
  out.matched_velocity_mm_s = weighted / weights;
  out.velocity_mm_s = out.matched_velocity_mm_s;
  out.velocity_err_mm_s = std::max(spread / std::sqrt(n), 0.1 * grid.pitch_mm / (dt_sum / n));
  if (std::abs(out.velocity_mm_s) * longest_dt < options.min_displacement_px * grid.pitch_mm) {
    out.refusal = MatchRefusal::below_pixel;
    out.velocity_mm_s = nan;
  }
  return out;
}

void judge_against_flux(PatternMatch& match, double q_mm2_s, double v_bar_mm_s) {
  if (match.refusal != MatchRefusal::none || !std::isfinite(match.velocity_mm_s)) return;
  if (std::abs(match.velocity_mm_s) <= 2.0 * match.velocity_err_mm_s) {
    match.refusal = MatchRefusal::not_moving;
    match.velocity_mm_s = nan;
    return;
  }
  if (!std::isfinite(q_mm2_s) || q_mm2_s == 0.0) return;
  const double direction = q_mm2_s > 0.0 ? 1.0 : -1.0;
  const double along = direction * match.velocity_mm_s, margin = 2.0 * match.velocity_err_mm_s;
  if (along < -margin) match.refusal = MatchRefusal::against_flux;
  else if (std::isfinite(v_bar_mm_s) && along < direction * v_bar_mm_s - margin) match.refusal = MatchRefusal::slower_than_bulk;
  if (match.refusal != MatchRefusal::none) match.velocity_mm_s = nan;
}

}  // namespace pileflow::analysis
