#include "core/ndt/calibrate.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <tuple>
#include <utility>

#include "core/analysis/least_squares.h"
#include "core/ndt/mesh.h"
#include "core/ndt/profile_transfer.h"
#include "core/ndt/solve.h"

namespace pileflow::ndt {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// One observed height that enters the fit.
struct Observation {
  std::size_t observed_frame = 0;
  std::size_t model_frame = 0;
  std::size_t bin = 0;
  double h_mm = 0.0;
  double weight = 1.0;  // w_i: 1 planar, r_i axisymmetric
};

// The model's output frames for the last few (c, mu): Levenberg–Marquardt asks for every
// residual at one parameter vector in turn, and the final Jacobian for four nearby ones.
class ModelRuns {
 public:
  explicit ModelRuns(Problem problem) : problem_(std::move(problem)) {}

  // Null when the solver failed at these parameters.
  const analysis::ProfileSeries* frames(double c, double mu) {
    for (const auto& entry : cache_) {
      if (entry.c == c && entry.mu == mu) return entry.frames ? &*entry.frames : nullptr;
    }
    Problem p = problem_;
    p.law.c = c;
    p.law.mu = mu;
    Entry entry{c, mu, std::nullopt};
    ++solves_;
    try {
      entry.frames = solve(p).profiles;
    } catch (const std::runtime_error&) {
      // Newton failed even on a much shortened step: no prediction at these parameters.
    }
    if (cache_.size() == kCapacity) cache_.pop_front();
    cache_.push_back(std::move(entry));
    return cache_.back().frames ? &*cache_.back().frames : nullptr;
  }

  std::size_t solves() const { return solves_; }

 private:
  struct Entry {
    double c, mu;
    std::optional<analysis::ProfileSeries> frames;
  };
  static constexpr std::size_t kCapacity = 8;
  Problem problem_;
  std::deque<Entry> cache_;
  std::size_t solves_ = 0;
};

std::string number(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

void check_grid(const analysis::ProfileGrid& grid, const Problem& model) {
  const Mesh mesh(model.geometry, model.disk_radius_mm, model.cells);
  const analysis::ProfileGrid expected = output_grid(mesh, model.output_bin_mm);
  const double tolerance = 1e-9 * expected.pitch_mm;
  if (grid.geometry != expected.geometry) {
    throw std::invalid_argument("profile fit: the profiles are " +
                                std::string(grid.geometry == Geometry::planar ? "planar" : "axisymmetric") +
                                " and the model is not");
  }
  if (std::abs(grid.pitch_mm - expected.pitch_mm) > tolerance || std::abs(grid.r0_mm - expected.r0_mm) > tolerance) {
    throw std::invalid_argument("profile fit: profile grid (first bin at r = " + number(grid.r0_mm) + " mm, pitch " +
                                number(grid.pitch_mm) + " mm) is not the model's output grid (first bin at " +
                                number(expected.r0_mm) + " mm, pitch " + number(expected.pitch_mm) + " mm)");
  }
  if (grid.size > expected.size) {
    throw std::invalid_argument("profile fit: the profiles have " + std::to_string(grid.size) +
                                " bins, more than the " + std::to_string(expected.size) + " on a disk of radius " +
                                number(model.disk_radius_mm) + " mm");
  }
}

double observed_height(double h, ProfileFitOptions::EmptyBins empty_bins) {
  if (std::isfinite(h)) return h;
  return empty_bins == ProfileFitOptions::EmptyBins::bare_floor ? 0.0 : kNaN;
}

// The data made ready: the model problem (started from the first frame, run to the last)
// and the observations that enter.
struct Prepared {
  Problem problem;
  std::vector<double> initial_h;  // the first frame as the model starts from it
  std::vector<Observation> points;
};

Prepared prepare(const analysis::ProfileSeries& observed, const Problem& model, const ProfileFitOptions& options) {
  if (observed.h_mm.size() < 2 || observed.t_s.size() != observed.h_mm.size()) {
    throw std::invalid_argument("profile fit: needs at least 2 frames with times, got " +
                                std::to_string(observed.h_mm.size()));
  }
  if (!(model.law.c > 0.0) || !(model.law.mu > 0.0)) {
    throw std::invalid_argument("profile fit: needs c > 0 and mu > 0, got c = " + number(model.law.c) +
                                ", mu = " + number(model.law.mu));
  }
  if (!(model.sample_rate_hz > 0.0)) throw std::invalid_argument("profile fit: sample rate must be positive");
  check_grid(observed.grid, model);

  // The initial pile: the first observed frame.
  Prepared out;
  const double t0 = observed.t_s.front();
  SampledProfile initial{observed.grid, {}};
  for (double h : observed.h_mm.front()) initial.h_mm.push_back(observed_height(h, options.empty_bins));
  if (std::none_of(initial.h_mm.begin(), initial.h_mm.end(), [](double h) { return std::isfinite(h) && h > 0.0; })) {
    throw std::invalid_argument("profile fit: the first frame (t = " + number(t0) + " s) holds no pile to start from");
  }

  // Which model frame each observed frame is, and the observations that enter.
  std::size_t last_model_frame = 0;
  for (std::size_t k = 0; k < observed.h_mm.size(); ++k) {
    const double position = (observed.t_s[k] - t0) * model.sample_rate_hz;
    const double frame = std::round(position);
    if (!(position >= -1e-3) || std::abs(position - frame) > 1e-3) {
      throw std::invalid_argument("profile fit: frame " + std::to_string(k) + " at t = " + number(observed.t_s[k]) +
                                  " s is not on the model's sampling (every " + number(1.0 / model.sample_rate_hz) +
                                  " s from t = " + number(t0) + " s)");
    }
    const auto j = static_cast<std::size_t>(frame);
    if (observed.h_mm[k].size() != observed.grid.size) {
      throw std::invalid_argument("profile fit: frame " + std::to_string(k) + " has " +
                                  std::to_string(observed.h_mm[k].size()) + " bins, the grid " +
                                  std::to_string(observed.grid.size));
    }
    for (std::size_t i = 0; i < observed.grid.size; ++i) {
      const double r = observed.grid.r(i);
      if (r > model.disk_radius_mm - options.edge_exclusion_mm) continue;
      const double h = observed_height(observed.h_mm[k][i], options.empty_bins);
      if (!std::isfinite(h)) continue;
      out.points.push_back({k, j, i, h, model.geometry == Geometry::planar ? 1.0 : r});
      last_model_frame = std::max(last_model_frame, j);
    }
  }
  if (out.points.size() < 3) {
    throw std::invalid_argument("profile fit: only " + std::to_string(out.points.size()) +
                                " observed heights enter the fit; at least 3 are needed");
  }
  out.initial_h = initial.h_mm;
  out.problem = model;
  out.problem.initial = std::move(initial);
  out.problem.duration_s = static_cast<double>(last_model_frame) / model.sample_rate_hz;
  return out;
}

// The misfits of the model frames `best` against the observations: overall, by radius, by time.
void fill_misfits(const Prepared& data, const analysis::ProfileSeries& observed, const analysis::ProfileSeries& best,
                  ProfileFit& fit) {
  fit.points = data.points.size();
  std::vector<Misfit> by_radius(observed.grid.size), by_time(observed.h_mm.size());
  std::vector<double> radius_norm(by_radius.size(), 0.0), time_norm(by_time.size(), 0.0);
  std::vector<double> radius_weighted(by_radius.size(), 0.0), time_weighted(by_time.size(), 0.0);
  double weighted = 0.0, norm = 0.0, squares = 0.0, change = 0.0;
  for (const Observation& o : data.points) {
    const double d = best.h_mm[o.model_frame][o.bin] - o.h_mm;
    weighted += o.weight * d * d;
    norm += o.weight * o.h_mm * o.h_mm;
    squares += d * d;
    const double h_start = data.initial_h[o.bin];
    if (std::isfinite(h_start)) change += o.weight * (o.h_mm - h_start) * (o.h_mm - h_start);
    for (auto [misfit, weighted_sum, norm_sum] :
         {std::tuple{&by_radius[o.bin], &radius_weighted[o.bin], &radius_norm[o.bin]},
          std::tuple{&by_time[o.observed_frame], &time_weighted[o.observed_frame], &time_norm[o.observed_frame]}}) {
      ++misfit->points;
      misfit->rms_mm += d * d;
      *weighted_sum += o.weight * d * d;
      *norm_sum += o.weight * o.h_mm * o.h_mm;
    }
  }
  fit.relative_l2 = norm > 0.0 ? std::sqrt(weighted / norm) : kNaN;
  fit.rms_mm = std::sqrt(squares / static_cast<double>(data.points.size()));
  fit.relative_change = norm > 0.0 ? std::sqrt(change / norm) : kNaN;
  auto finish = [](std::vector<Misfit>& misfits, const std::vector<double>& weighted_sums,
                   const std::vector<double>& norms, auto position_of, std::vector<Misfit>& out) {
    for (std::size_t n = 0; n < misfits.size(); ++n) {
      Misfit m = misfits[n];
      if (m.points == 0) continue;
      m.position = position_of(n);
      m.rms_mm = std::sqrt(m.rms_mm / static_cast<double>(m.points));
      m.relative_l2 = norms[n] > 0.0 ? std::sqrt(weighted_sums[n] / norms[n]) : kNaN;
      out.push_back(m);
    }
  };
  finish(by_radius, radius_weighted, radius_norm, [&](std::size_t i) { return observed.grid.r(i); }, fit.by_radius);
  finish(by_time, time_weighted, time_norm, [&](std::size_t k) { return observed.t_s[k]; }, fit.by_time);
  fit.frames = fit.by_time.size();
}

}  // namespace

ProfileFit fit_profile(const analysis::ProfileSeries& observed, const Problem& model,
                       const ProfileFitOptions& options) {
  if (!(model.law.mu > options.mu_min) || !(model.law.mu < options.mu_max) || !(options.mu_min >= 0.0)) {
    throw std::invalid_argument("profile fit: the start needs mu_min < mu < mu_max and mu_min >= 0, got mu = " +
                                number(model.law.mu) + ", mu_min = " + number(options.mu_min) + ", mu_max = " +
                                number(options.mu_max));
  }
  const Prepared data = prepare(observed, model, options);
  const std::vector<Observation>& points = data.points;
  ModelRuns runs(data.problem);

  // fit_curve's points: x is the index of the observation, sigma = 1/sqrt(w).
  analysis::CurveData curve_data;
  for (std::size_t n = 0; n < points.size(); ++n) {
    curve_data.x.push_back(static_cast<double>(n));
    curve_data.y.push_back(points[n].h_mm);
    curve_data.sigma.push_back(1.0 / std::sqrt(points[n].weight));
  }
  const analysis::Model predicted = [&](const Eigen::VectorXd& p, double x) {
    const analysis::ProfileSeries* frames = runs.frames(p[0], p[1]);
    if (frames == nullptr) return kNaN;
    const Observation& o = points[static_cast<std::size_t>(x)];
    return frames->h_mm[o.model_frame][o.bin];
  };
  const double mu_min = options.mu_min, mu_max = options.mu_max;
  const analysis::ParameterMap to_model = [mu_min, mu_max](const Eigen::VectorXd& internal) {
    Eigen::VectorXd p(2);
    p << std::exp(internal[0]), mu_min + (mu_max - mu_min) / (1.0 + std::exp(-internal[1]));
    return p;
  };
  const double share = (model.law.mu - mu_min) / (mu_max - mu_min);
  Eigen::VectorXd start(2);
  start << std::log(model.law.c), std::log(share / (1.0 - share));
  const analysis::CurveFit curve = analysis::fit_curve(predicted, to_model, start, curve_data);

  ProfileFit fit;
  fit.c = curve.parameters[0];
  fit.mu = curve.parameters[1];
  fit.c_err = std::sqrt(curve.covariance(0, 0));
  fit.mu_err = std::sqrt(curve.covariance(1, 1));
  fit.correlation = curve.covariance(0, 1) / (fit.c_err * fit.mu_err);

  const analysis::ProfileSeries* best = runs.frames(fit.c, fit.mu);
  fit.solves = runs.solves();
  if (best == nullptr) {
    fit.note = "the model fails to solve at the fitted c = " + number(fit.c) + ", mu = " + number(fit.mu);
    return fit;
  }
  fill_misfits(data, observed, *best, fit);

  // Failure modes, each with its reason instead of numbers that look like a result.
  const std::string at = " (c = " + number(fit.c) + ", mu = " + number(fit.mu) + " after " +
                         std::to_string(fit.solves) + " model runs)";
  const std::string flow = "the pile changed by " + number(100.0 * fit.relative_change) +
                           " % (relative L2) over the run against a best misfit of " +
                           number(100.0 * fit.relative_l2) + " %";
  const double bound_margin = 1e-3 * (mu_max - mu_min);
  if (fit.mu > mu_max - bound_margin) {
    fit.note = "mu ran to its upper bound mu_max = " + number(mu_max) + at +
               ": the profiles prefer a law without the divergence at s = mu, close to v_bar = K s with K = c v_vib / "
               "mu^2 = " + number(fit.c * model.law.v_vib_mm_s / (fit.mu * fit.mu)) + " mm/s (misfit " +
               number(100.0 * fit.relative_l2) + " %)";
  } else if (mu_min > 0.0 && fit.mu < mu_min + bound_margin) {
    fit.note = "mu ran to its lower bound mu_min = " + number(mu_min) + at;
  } else if (!curve.converged) {
    fit.note = "the least-squares fit did not converge" + at;
  } else if (!(fit.c_err <= options.max_relative_error * fit.c) ||
             !(fit.mu_err <= options.max_relative_error * fit.mu)) {
    fit.note = "the profiles do not determine c and mu: c = " + number(fit.c) + " +- " + number(fit.c_err) +
               ", mu = " + number(fit.mu) + " +- " + number(fit.mu_err) + "; " + flow + " (a pile that does not flow?)";
  } else {
    fit.ok = true;
  }
  return fit;
}

ProfileFit profile_misfit(const analysis::ProfileSeries& observed, const Problem& model,
                          const ProfileFitOptions& options) {
  const Prepared data = prepare(observed, model, options);
  ProfileFit fit;
  fit.c = model.law.c;
  fit.mu = model.law.mu;
  fit.c_err = fit.mu_err = fit.correlation = kNaN;
  fit.solves = 1;
  try {
    fill_misfits(data, observed, solve(data.problem).profiles, fit);
    fit.ok = true;
  } catch (const std::runtime_error& e) {
    fit.note = std::string("the model fails to solve: ") + e.what();
  }
  return fit;
}

}  // namespace pileflow::ndt
