#include "core/analysis/velocity_profile.h"

#include <cmath>
#include <map>
#include <stdexcept>
#include <unordered_map>

#include "core/analysis/least_squares.h"
#include "core/analysis/profile_ops.h"

namespace pileflow::analysis {
namespace {

constexpr double min_thickness_in_grains = 5.0;  // SPEC §7.6: h > 5 d

struct Accumulator {
  double sum = 0.0, sum_sq = 0.0;
  std::size_t n = 0;
};

}  // namespace

VelocityProfile velocity_profile(const GrainFrame& a, const GrainFrame& b,
                                 const std::vector<double>& h_profile_on_grid, const ProfileGrid& grid,
                                 double r_mm, double column_width_mm, double grain_d_mm) {
  const double dt = b.t_s - a.t_s;
  if (!(dt > 0.0)) throw std::invalid_argument("velocity_profile: frame b must be later than frame a");
  if (!(grain_d_mm > 0.0) || !(column_width_mm > 0.0)) {
    throw std::invalid_argument("velocity_profile: grain_d_mm and column_width_mm must be positive");
  }
  const bool axisymmetric = grid.geometry == Geometry::axisymmetric;
  VelocityProfile out;
  out.t_a_s = a.t_s;
  out.t_b_s = b.t_s;
  out.r_mm = r_mm;
  out.h_mm = value_at(grid, h_profile_on_grid, r_mm);
  if (!std::isfinite(out.h_mm)) return out;

  std::unordered_map<std::uint64_t, std::size_t> in_b;
  in_b.reserve(b.id.size());
  for (std::size_t j = 0; j < b.id.size(); ++j) in_b.emplace(b.id[j], j);

  std::map<long, Accumulator> by_depth;
  for (std::size_t i = 0; i < a.id.size(); ++i) {
    const auto found = in_b.find(a.id[i]);
    if (found == in_b.end()) continue;
    const std::size_t j = found->second;
    const double x = 0.5 * (a.x[i] + b.x[j]);
    const double y = axisymmetric ? 0.5 * (a.y[i] + b.y[j]) : 0.0;
    const double radius = axisymmetric ? std::hypot(x, y) : std::abs(x);
    if (std::abs(radius - r_mm) > 0.5 * column_width_mm || !(radius > 0.0)) continue;
    const double outward = axisymmetric
                               ? ((b.x[j] - a.x[i]) * x + (b.y[j] - a.y[i]) * y) / radius
                               : (x < 0.0 ? -1.0 : 1.0) * (b.x[j] - a.x[i]);
    const double depth = out.h_mm - 0.5 * (a.z[i] + b.z[j]);
    const double v = outward / dt;
    auto& acc = by_depth[static_cast<long>(std::floor(depth / grain_d_mm))];
    acc.sum += v, acc.sum_sq += v * v, ++acc.n;
  }
  for (const auto& [k, acc] : by_depth) {
    VelocityBin bin;
    bin.depth_mm = (static_cast<double>(k) + 0.5) * grain_d_mm;
    bin.grains = acc.n;
    bin.velocity_mm_s = acc.sum / static_cast<double>(acc.n);
    if (acc.n > 1) {
      const double n = static_cast<double>(acc.n);
      const double variance = std::max(0.0, (acc.sum_sq - acc.sum * acc.sum / n) / (n - 1.0));
      bin.std_error_mm_s = std::sqrt(variance / n);
    }
    out.bins.push_back(bin);
  }
  return out;
}

SurfaceFlow fit_exponential(const VelocityProfile& profile, double grain_d_mm) {
  SurfaceFlow out;
  if (!(profile.h_mm > min_thickness_in_grains * grain_d_mm)) {
    out.note = "too thin (h <= 5 d)";
    return out;
  }
  CurveData data;
  for (const auto& bin : profile.bins) {
    if (bin.depth_mm < 0.5 * profile.h_mm && std::isfinite(bin.velocity_mm_s)) {
      data.x.push_back(bin.depth_mm);
      data.y.push_back(bin.velocity_mm_s);
      data.sigma.push_back(1.0 / std::sqrt(static_cast<double>(bin.grains)));
    }
  }
  out.points = data.x.size();
  if (out.points < 3) {
    out.note = "fewer than 3 depth bins in the upper half";
    return out;
  }
  // Start from a line through ln v on the positive bins.
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < data.x.size(); ++i) {
    if (data.y[i] > 0.0) {
      const double ly = std::log(data.y[i]);
      n += 1, sx += data.x[i], sy += ly, sxx += data.x[i] * data.x[i], sxy += data.x[i] * ly;
    }
  }
  double v0 = data.y.front(), h_s = 0.25 * profile.h_mm;
  if (n >= 2 && n * sxx - sx * sx > 0) {
    const double gradient = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    if (gradient < 0) {
      h_s = -1.0 / gradient;
      v0 = std::exp((sy - gradient * sx) / n);
    }
  }
  const Model model = [](const Eigen::VectorXd& p, double depth) { return p[0] * std::exp(-depth / p[1]); };
  const ParameterMap to_model = [](const Eigen::VectorXd& q) { return Eigen::Vector2d(q[0], std::exp(q[1])).eval(); };
  const CurveFit cf = fit_curve(model, to_model, Eigen::Vector2d(v0, std::log(h_s)), data);
  out.v_t0_mm_s = cf.parameters[0];
  out.h_s_mm = cf.parameters[1];
  out.v_t0_err_mm_s = std::sqrt(cf.covariance(0, 0));
  out.h_s_err_mm = std::sqrt(cf.covariance(1, 1));
  out.ok = cf.converged && std::isfinite(out.h_s_err_mm);
  if (!out.ok) out.note = "the exponential fit did not converge";
  return out;
}

}  // namespace pileflow::analysis
