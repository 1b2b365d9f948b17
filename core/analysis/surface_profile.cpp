#include "core/analysis/surface_profile.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace pileflow::analysis {
namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t smoothing_bins = 5;         // SPEC §7.1: 5 d centred average
constexpr std::size_t min_finite_in_window = 3;

double grain_top(const GrainFrame& f, std::size_t k) { return f.z[k] + 0.5 * f.d[k]; }

// Bin index of a radial position, or bins when outside the grid.
std::size_t bin_of(double r, double bin_mm, std::size_t bins) {
  if (!(r >= 0.0)) return bins;
  const double b = std::floor(r / bin_mm);
  return b < static_cast<double>(bins) ? static_cast<std::size_t>(b) : bins;
}

void keep_highest(double& slot, double top) {
  if (std::isnan(slot) || top > slot) slot = top;
}

std::vector<double> mean_of_flanks(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> out(a.size(), nan);
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool fa = std::isfinite(a[i]), fb = std::isfinite(b[i]);
    if (fa && fb) out[i] = 0.5 * (a[i] + b[i]);
    else if (fa) out[i] = a[i];
    else if (fb) out[i] = b[i];
  }
  return out;
}

SurfaceProfile planar_profile(const GrainFrame& f, double bin_mm, std::size_t bins) {
  std::vector<double> left(bins, nan), right(bins, nan);
  for (std::size_t k = 0; k < f.x.size(); ++k) {
    const double top = grain_top(f, k);
    if (!(top > 0.0)) continue;
    const std::size_t i = bin_of(std::abs(f.x[k]), bin_mm, bins);
    if (i == bins) continue;
    keep_highest(f.x[k] < 0.0 ? left[i] : right[i], top);
  }
  SurfaceProfile p;
  p.raw_mm = mean_of_flanks(left, right);
  p.h_mm = mean_of_flanks(moving_average_5(left), moving_average_5(right));
  return p;
}

SurfaceProfile axisymmetric_profile(const GrainFrame& f, double bin_mm, std::size_t bins,
                                    double grain_d_mm) {
  std::vector<std::size_t> sectors(bins), first(bins);
  std::size_t total = 0;
  for (std::size_t i = 0; i < bins; ++i) {
    const double r_mid = (static_cast<double>(i) + 0.5) * bin_mm;
    sectors[i] = std::max<std::size_t>(
        1, static_cast<std::size_t>(std::lround(2.0 * std::numbers::pi * r_mid / grain_d_mm)));
    first[i] = total;
    total += sectors[i];
  }
  std::vector<double> sector_top(total, nan);
  for (std::size_t k = 0; k < f.x.size(); ++k) {
    const double top = grain_top(f, k);
    if (!(top > 0.0)) continue;
    const std::size_t i = bin_of(std::hypot(f.x[k], f.y[k]), bin_mm, bins);
    if (i == bins) continue;
    const double turn = (std::atan2(f.y[k], f.x[k]) + std::numbers::pi) / (2.0 * std::numbers::pi);
    const auto s = std::min(sectors[i] - 1, static_cast<std::size_t>(turn * static_cast<double>(sectors[i])));
    keep_highest(sector_top[first[i] + s], top);
  }
  SurfaceProfile p;
  p.raw_mm.assign(bins, nan);
  for (std::size_t i = 0; i < bins; ++i) {
    double sum = 0.0;
    std::size_t filled = 0;
    for (std::size_t s = 0; s < sectors[i]; ++s) {
      const double top = sector_top[first[i] + s];
      if (std::isfinite(top)) sum += top, ++filled;
    }
    if (filled > 0) p.raw_mm[i] = sum / static_cast<double>(filled);
  }
  p.h_mm = moving_average_5(p.raw_mm);
  return p;
}

}  // namespace

std::vector<double> moving_average_5(const std::vector<double>& raw) {
  const std::size_t n = raw.size(), half = smoothing_bins / 2;
  std::vector<double> out(n, nan);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t lo = i >= half ? i - half : 0, hi = std::min(n - 1, i + half);
    double sum = 0.0;
    std::size_t finite = 0;
    for (std::size_t j = lo; j <= hi; ++j) {
      if (std::isfinite(raw[j])) sum += raw[j], ++finite;
    }
    if (finite >= min_finite_in_window) out[i] = sum / static_cast<double>(finite);
  }
  return out;
}

SurfaceProfile surface_profile(const GrainFrame& frame, Geometry geometry, double bin_mm,
                               std::size_t bins, double grain_d_mm) {
  if (!(bin_mm > 0.0) || !(grain_d_mm > 0.0)) {
    throw std::invalid_argument("surface_profile: bin_mm and grain_d_mm must be positive");
  }
  const std::size_t n = frame.x.size();
  if (frame.z.size() != n || frame.d.size() != n ||
      (geometry == Geometry::axisymmetric && frame.y.size() != n)) {
    throw std::invalid_argument("surface_profile: frame arrays x, y, z, d differ in length");
  }
  SurfaceProfile p;
  switch (geometry) {
    case Geometry::planar: p = planar_profile(frame, bin_mm, bins); break;
    case Geometry::axisymmetric: p = axisymmetric_profile(frame, bin_mm, bins, grain_d_mm); break;
  }
  p.grid = ProfileGrid{geometry, 0.5 * bin_mm, bin_mm, bins};
  return p;
}

ProfileGrid pile_profile_grid(Geometry geometry, double disk_radius_mm, double grain_d_mm) {
  ProfileGrid grid;
  grid.geometry = geometry;
  grid.pitch_mm = grain_d_mm;
  grid.r0_mm = 0.5 * grain_d_mm;  // bin centres (i + 0.5) d, SPEC §7.1
  grid.size = static_cast<std::size_t>(std::ceil(disk_radius_mm / grain_d_mm));
  return grid;
}

std::vector<double> pile_profile(const GrainFrame& frame, const ProfileGrid& grid, double grain_d_mm) {
  return surface_profile(frame, grid.geometry, grid.pitch_mm, grid.size, grain_d_mm).h_mm;
}

}  // namespace pileflow::analysis
