#include "core/analysis/profile_ops.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <limits>
#include <stdexcept>

namespace pileflow::analysis {

double value_at(const ProfileGrid& grid, const std::vector<double>& h, double r_mm) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  if (grid.size == 0 || h.size() < grid.size) return nan;
  const double u = (r_mm - grid.r0_mm) / grid.pitch_mm;
  const double last = static_cast<double>(grid.size - 1);
  if (!(u >= 0.0) || u > last) return nan;
  if (grid.size == 1) return h[0];
  const auto i = static_cast<std::size_t>(std::min(std::floor(u), last - 1.0));
  const double w = u - static_cast<double>(i);
  return (1.0 - w) * h[i] + w * h[i + 1];
}

std::vector<double> mean_profile(const std::vector<double>& a, const std::vector<double>& b) {
  if (a.size() != b.size()) throw std::invalid_argument("mean_profile: profiles differ in length");
  std::vector<double> out(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) out[i] = 0.5 * (a[i] + b[i]);
  return out;
}

std::size_t nearest_frame(const std::vector<double>& t_s, double t) {
  if (t_s.empty()) throw std::invalid_argument("nearest_frame: no frames");
  const auto it = std::lower_bound(t_s.begin(), t_s.end(), t);
  if (it == t_s.end()) return t_s.size() - 1;
  if (it == t_s.begin()) return 0;
  const auto after = static_cast<std::size_t>(it - t_s.begin());
  return (t - t_s[after - 1] <= t_s[after] - t) ? after - 1 : after;
}

double profile_volume(const ProfileGrid& grid, const std::vector<double>& h) {
  double volume = 0.0;
  for (std::size_t i = 0; i < h.size(); ++i) {
    if (!std::isfinite(h[i])) continue;
    const double width = grid.geometry == Geometry::planar ? 2.0 : 2.0 * std::numbers::pi * grid.r(i);
    volume += h[i] * width * grid.pitch_mm;
  }
  return volume;
}

}  // namespace pileflow::analysis
