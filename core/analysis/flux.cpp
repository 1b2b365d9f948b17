#include "core/analysis/flux.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "core/analysis/profile_ops.h"

namespace pileflow::analysis {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// Fills NaN runs by linear interpolation (constant before the first / after the last
// finite point); returns the longest filled run in grid points up to index last.
std::size_t bridge_gaps(std::vector<double>& v, std::size_t last) {
  std::size_t longest = 0;
  std::size_t i = 0;
  const std::size_t n = v.size();
  std::ptrdiff_t prev = -1;
  while (i < n) {
    if (std::isfinite(v[i])) {
      prev = static_cast<std::ptrdiff_t>(i++);
      continue;
    }
    std::size_t j = i;
    while (j < n && !std::isfinite(v[j])) ++j;
    if (i <= last) longest = std::max(longest, std::min(j, last + 1) - i);
    for (std::size_t k = i; k < j; ++k) {
      if (prev < 0 && j == n) v[k] = nan;
      else if (prev < 0) v[k] = v[j];
      else if (j == n) v[k] = v[static_cast<std::size_t>(prev)];
      else {
        const double w = static_cast<double>(k - static_cast<std::size_t>(prev)) /
                         static_cast<double>(j - static_cast<std::size_t>(prev));
        v[k] = (1.0 - w) * v[static_cast<std::size_t>(prev)] + w * v[j];
      }
    }
    i = j;
  }
  return longest;
}

// Mean of the finite points within two grid pitches of r: h at r when a dropout sits on it.
double local_mean(const ProfileGrid& grid, const std::vector<double>& h, double r_mm) {
  double sum = 0.0;
  int count = 0;
  for (std::size_t i = 0; i < grid.size; ++i) {
    if (std::abs(grid.r(i) - r_mm) <= 2.0 * grid.pitch_mm && std::isfinite(h[i])) sum += h[i], ++count;
  }
  return count > 0 ? sum / count : nan;
}

}  // namespace

double flux_at(const ProfileGrid& grid, const std::vector<double>& h_before,
               const std::vector<double>& h_after, double dt_s, double r_mm) {
  if (!(dt_s > 0.0)) throw std::invalid_argument("flux_at: the time window must be positive");
  if (h_before.size() < grid.size || h_after.size() < grid.size) {
    throw std::invalid_argument("flux_at: profiles are shorter than their grid");
  }
  if (grid.size < 2 || !(r_mm > 0.0) || r_mm < grid.r(0) || r_mm > grid.r(grid.size - 1)) return nan;

  std::vector<double> change(grid.size);
  for (std::size_t i = 0; i < grid.size; ++i) {
    change[i] = h_after[i] - h_before[i];
    if (!std::isfinite(change[i]) && grid.r(i) < grid.wall_radius_mm) change[i] = 0.0;
  }
  const auto last = static_cast<std::size_t>(std::ceil((r_mm - grid.r0_mm) / grid.pitch_mm));
  const std::size_t longest_gap = bridge_gaps(change, std::min(last, grid.size - 1));
  if (static_cast<double>(longest_gap) * grid.pitch_mm > flux_max_gap_mm) return nan;
  if (!std::isfinite(change[0])) return nan;

  const bool axisymmetric = grid.geometry == Geometry::axisymmetric;
  const auto weight = [axisymmetric](double r) { return axisymmetric ? r : 1.0; };
  // Simpson's rule is exact for (linear change) x (linear weight) on each piece.
  const auto piece = [&](double a, double b, double change_a, double change_b) {
    const double mid = 0.5 * (change_a + change_b);
    return (b - a) / 6.0 * (change_a * weight(a) + 4.0 * mid * weight(0.5 * (a + b)) + change_b * weight(b));
  };
  double integral = 0.0;
  if (grid.r0_mm > 0.0) integral += piece(0.0, std::min(grid.r0_mm, r_mm), change[0], change[0]);
  for (std::size_t i = 0; i + 1 < grid.size && grid.r(i) < r_mm; ++i) {
    const double a = grid.r(i), b = std::min(grid.r(i + 1), r_mm);
    const double w = (b - a) / grid.pitch_mm;
    integral += piece(a, b, change[i], (1.0 - w) * change[i] + w * change[i + 1]);
  }
  const double per_length = axisymmetric ? r_mm : 1.0;
  return -integral / (per_length * dt_s);
}

TransportAt transport_at(const ProfileGrid& grid, const std::vector<double>& h_before,
                         const std::vector<double>& h_after, double dt_s, double r_mm,
                         double slope_half_window_mm) {
  const std::vector<double> mean = mean_profile(h_before, h_after);
  TransportAt out;
  out.h_mm = value_at(grid, mean, r_mm);
  if (std::isnan(out.h_mm)) out.h_mm = local_mean(grid, mean, r_mm);
  out.slope = slope_at(grid, mean, r_mm, slope_half_window_mm);
  out.q_mm2_s = flux_at(grid, h_before, h_after, dt_s, r_mm);
  out.v_bar_mm_s = out.h_mm > 0.0 ? out.q_mm2_s / out.h_mm : nan;
  return out;
}

}  // namespace pileflow::analysis
