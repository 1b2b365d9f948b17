#include "core/ndt/solve.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "core/ndt/profile_transfer.h"

namespace pileflow::ndt {
namespace {

void check(const Problem& p) {
  auto refuse = [](const std::string& what) { throw std::invalid_argument("ndt problem: " + what); };
  if (!(p.law.c > 0.0)) refuse("c must be positive");
  if (!(p.law.mu > 0.0)) refuse("mu must be positive");
  if (!(p.law.v_vib_mm_s >= 0.0)) refuse("v_vib must be non-negative");
  if (!(p.law.cap_margin > 0.0 && p.law.cap_margin < 1.0)) refuse("cap_margin must lie in (0, 1)");
  if (!(p.disk_radius_mm > 0.0)) refuse("disk radius must be positive");
  if (p.cells < 2) refuse("at least 2 cells are needed");
  if (!(p.duration_s >= 0.0)) refuse("duration must be non-negative");
  if (!(p.sample_rate_hz > 0.0)) refuse("sample rate must be positive");
  if (!(p.max_time_step_s > 0.0)) refuse("time step must be positive");
  if (!(p.output_bin_mm > 0.0)) refuse("output bin width must be positive");
}

// Advances h by one frame interval in `substeps` equal steps, halving a step whose Newton
// iteration fails.
double advance_frame(ImplicitStep& stepper, std::vector<double>& h, double interval,
                     std::size_t substeps, double t_frame, SolveStats& stats) {
  double outflow = 0.0;
  const double dt = interval / static_cast<double>(substeps);
  for (std::size_t k = 0; k < substeps; ++k) {
    double remaining = dt;
    double step = dt;
    int depth = 0;
    while (remaining > 0.0) {
      step = std::min(step, remaining);
      if (auto outcome = stepper.advance(h, step)) {
        outflow += outcome->outflow_volume;
        stats.newton_iterations += static_cast<std::size_t>(outcome->newton_iterations);
        ++stats.steps;
        remaining -= step;
        if (depth > 0) {
          step *= 2.0;  // grow back towards the nominal step after a shortened one
          --depth;
        }
        if (remaining < 1e-12 * dt) remaining = 0.0;
      } else {
        if (++depth > 20) {
          std::ostringstream msg;
          msg << "ndt: Newton failed near t = " << t_frame << " s even with step " << step << " s";
          throw std::runtime_error(msg.str());
        }
        step *= 0.5;
        ++stats.step_halvings;
      }
    }
  }
  return outflow;
}

}  // namespace

Solution solve(const Problem& problem, const ProgressCallback& progress) {
  check(problem);
  const Mesh mesh(problem.geometry, problem.disk_radius_mm, problem.cells);
  ImplicitStep stepper(mesh, problem.law, problem.newton);
  std::vector<double> h = initial_heights(mesh, problem.initial);

  const double interval = 1.0 / problem.sample_rate_hz;
  const auto frames = static_cast<std::size_t>(std::floor(problem.duration_s * problem.sample_rate_hz + 1e-9)) + 1;
  const auto substeps = static_cast<std::size_t>(std::ceil(interval / problem.max_time_step_s - 1e-9));

  Solution out;
  out.stats.time_step_s = interval / static_cast<double>(substeps);
  out.profiles.grid = output_grid(mesh, problem.output_bin_mm);
  out.cell_profiles.grid = {problem.geometry, 0.5 * mesh.spacing_mm(), mesh.spacing_mm(), mesh.cells};
  double outflow = 0.0;
  for (std::size_t frame = 0; frame < frames; ++frame) {
    const double t = static_cast<double>(frame) * interval;
    if (frame > 0) outflow += advance_frame(stepper, h, interval, substeps, t, out.stats);
    out.profiles.t_s.push_back(t);
    out.profiles.h_mm.push_back(bin_averages(mesh, h, out.profiles.grid));
    out.cell_profiles.t_s.push_back(t);
    out.cell_profiles.h_mm.push_back(h);
    out.volume.push_back(mesh.volume(h));
    out.outflow_volume.push_back(outflow);
    if (progress) {
      progress({t, problem.duration_s > 0.0 ? std::min(1.0, t / problem.duration_s) : 1.0});
    }
  }
  return out;
}

}  // namespace pileflow::ndt
