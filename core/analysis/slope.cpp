#include "core/analysis/slope.h"

#include <cmath>
#include <limits>

namespace pileflow::analysis {

SlopeAt slope_at(const ProfileGrid& grid, const std::vector<double>& h, double r_mm,
                 double half_window_mm) {
  SlopeAt out;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.gradient = out.slope = out.lowest_h_mm = nan;
  if (grid.size == 0 || h.size() < grid.size || !(half_window_mm > 0.0)) return out;

  const double lo = r_mm - half_window_mm, hi = r_mm + half_window_mm;
  const double nominal = 2.0 * half_window_mm / grid.pitch_mm + 1.0;
  out.clipped = lo < grid.r(0) - 1e-9 * grid.pitch_mm || hi > grid.r(grid.size - 1) + 1e-9 * grid.pitch_mm;

  // Centred sums keep the normal equations well conditioned.
  double n = 0.0, su = 0.0, sh = 0.0, suu = 0.0, suh = 0.0;
  for (std::size_t i = 0; i < grid.size; ++i) {
    const double r = grid.r(i);
    if (r < lo - 1e-9 * grid.pitch_mm || r > hi + 1e-9 * grid.pitch_mm || !std::isfinite(h[i])) continue;
    const double u = r - r_mm;
    if (std::isnan(out.lowest_h_mm) || h[i] < out.lowest_h_mm) out.lowest_h_mm = h[i];
    n += 1.0, su += u, sh += h[i], suu += u * u, suh += u * h[i];
  }
  out.points = static_cast<std::size_t>(n);
  if (n < 3.0 || n < 0.5 * nominal) return out;
  const double denominator = n * suu - su * su;
  if (!(denominator > 0.0)) return out;
  out.gradient = (n * suh - su * sh) / denominator;
  out.slope = std::abs(out.gradient);
  return out;
}

double repose_slope_of(const ProfileGrid& grid, const std::vector<double>& h, double disk_radius_mm) {
  return slope_at(grid, h, 0.5 * disk_radius_mm, 0.3 * disk_radius_mm).slope;
}

}  // namespace pileflow::analysis
