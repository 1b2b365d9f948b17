#include "core/ndt/profile_transfer.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "core/analysis/lab_file.h"

namespace pileflow::ndt {
namespace {

// Integral of h over [a, b] with the measure of the geometry (dr or r dr), for
// piecewise-constant or analytic integrands expressed by the caller.
double measure_between(Geometry geometry, double a, double b) {
  switch (geometry) {
    case Geometry::planar:
      return b - a;
    case Geometry::axisymmetric:
      return 0.5 * (b * b - a * a);
  }
  return b - a;
}

// Integral of max(0, B - r) over [a, b] with the geometry's measure.
double cone_integral(Geometry geometry, double base, double a, double b) {
  const double m = std::min(b, base);
  if (m <= a) return 0.0;
  switch (geometry) {
    case Geometry::planar:
      return base * (m - a) - 0.5 * (m * m - a * a);
    case Geometry::axisymmetric:
      return 0.5 * base * (m * m - a * a) - (m * m * m - a * a * a) / 3.0;
  }
  return 0.0;
}

// The samples with NaN gaps bridged linearly; throws if no sample is finite.
std::vector<double> bridged(const std::vector<double>& h) {
  std::vector<std::size_t> finite;
  for (std::size_t i = 0; i < h.size(); ++i) {
    if (std::isfinite(h[i])) finite.push_back(i);
  }
  if (finite.empty()) {
    throw std::invalid_argument("initial profile has no finite height");
  }
  std::vector<double> out(h.size());
  for (std::size_t i = 0; i < h.size(); ++i) {
    auto next = std::lower_bound(finite.begin(), finite.end(), i);
    if (next == finite.end()) {
      out[i] = h[finite.back()];
    } else if (*next == i || next == finite.begin()) {
      out[i] = h[*next];
    } else {
      const std::size_t hi = *next;
      const std::size_t lo = *(next - 1);
      const double w = static_cast<double>(i - lo) / static_cast<double>(hi - lo);
      out[i] = (1.0 - w) * h[lo] + w * h[hi];
    }
  }
  return out;
}

}  // namespace

std::vector<double> cell_averages(const Mesh& mesh, const Cone& cone) {
  std::vector<double> h(mesh.cells);
  for (std::size_t i = 0; i < mesh.cells; ++i) {
    const double a = mesh.face_r(i);
    const double b = mesh.face_r(i + 1);
    h[i] = cone.slope * cone_integral(mesh.geometry, cone.base_radius_mm, a, b) /
           measure_between(mesh.geometry, a, b);
  }
  return h;
}

std::vector<double> cell_values(const Mesh& mesh, const SampledProfile& profile) {
  const auto& grid = profile.grid;
  if (profile.h_mm.size() != grid.size || grid.size == 0 || !(grid.pitch_mm > 0.0)) {
    throw std::invalid_argument("initial profile: heights do not match its grid");
  }
  const std::vector<double> samples = bridged(profile.h_mm);
  const double r_last = grid.r(grid.size - 1);
  std::vector<double> h(mesh.cells);
  for (std::size_t i = 0; i < mesh.cells; ++i) {
    const double r = mesh.centre_r(i);
    double value = 0.0;
    if (r <= grid.r0_mm) {
      value = samples.front();  // flat top: the profile is symmetric about the centre
    } else if (r >= r_last) {
      // Linearly down to zero at the disk edge, where the free-outflow edge holds h = 0.
      const double span = mesh.radius_mm - r_last;
      value = span > 0.0 ? samples.back() * std::max(0.0, mesh.radius_mm - r) / span : 0.0;
    } else {
      const double x = (r - grid.r0_mm) / grid.pitch_mm;
      const auto k = std::min(static_cast<std::size_t>(x), grid.size - 2);
      const double w = x - static_cast<double>(k);
      value = (1.0 - w) * samples[k] + w * samples[k + 1];
    }
    h[i] = std::max(value, 0.0);
  }
  return h;
}

std::vector<double> initial_heights(const Mesh& mesh, const InitialProfile& initial) {
  if (const auto* cone = std::get_if<Cone>(&initial)) return cell_averages(mesh, *cone);
  return cell_values(mesh, std::get<SampledProfile>(initial));
}

analysis::ProfileGrid output_grid(const Mesh& mesh, double bin_mm) {
  analysis::ProfileGrid grid;
  grid.geometry = mesh.geometry;
  grid.pitch_mm = bin_mm;
  grid.r0_mm = 0.5 * bin_mm;
  grid.size = static_cast<std::size_t>(std::ceil(mesh.radius_mm / bin_mm - 1e-9));
  return grid;
}

std::vector<double> bin_averages(const Mesh& mesh, const std::vector<double>& h,
                                 const analysis::ProfileGrid& grid) {
  const double dr = mesh.spacing_mm();
  std::vector<double> out(grid.size, 0.0);
  for (std::size_t b = 0; b < grid.size; ++b) {
    const double lo = std::max(0.0, grid.r(b) - 0.5 * grid.pitch_mm);
    const double hi = std::min(mesh.radius_mm, grid.r(b) + 0.5 * grid.pitch_mm);
    if (!(hi > lo)) {
      out[b] = 0.0;
      continue;
    }
    auto first = static_cast<std::size_t>(std::floor(lo / dr));
    if (first > 0) --first;  // guard against lo / dr rounding up past a face
    double weighted = 0.0;
    for (std::size_t i = first; i < mesh.cells && mesh.face_r(i) < hi; ++i) {
      const double a = std::max(lo, mesh.face_r(i));
      const double c = std::min(hi, mesh.face_r(i + 1));
      if (c > a) weighted += h[i] * measure_between(mesh.geometry, a, c);
    }
    out[b] = weighted / measure_between(mesh.geometry, lo, hi);
  }
  return out;
}

SampledProfile settled_profile_from_csv(const std::string& csv, const std::string& ndt_initial) {
  std::istringstream in(csv);
  const auto lab = analysis::read_lab_profiles(in, "settled_profile.csv of " + ndt_initial);
  if (lab.series.h_mm.empty()) {
    throw std::runtime_error("ndt_initial = " + ndt_initial + ": the settled profile is empty");
  }
  return SampledProfile{lab.series.grid, lab.series.h_mm.front()};
}

}  // namespace pileflow::ndt
