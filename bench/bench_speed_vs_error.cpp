// Speed against error for every fidelity of one scene.
//
// Continuum half (this file so far): the NDT model of SPEC §10 on grids from coarse to
// fine and steps from long to short, each timed (wall clock) and compared with the finest
// run: the relative L2 error of h(r, t) over the whole run on the DEM profile grid, and
// the c and mu that the SPEC §7/§8 analysis recovers from its profiles. The DEM half
// (dt = t_col/10, /20, /40; k_n = 1e4, 1e5; a small 3D pile) and the calibration of the
// continuum model from the DEM reference join it once the DEM job pipeline exists.
//
//   build/bench_speed_vs_error [--preset NAME] [--set key=value ...]
//
// defaults: --preset paper-2d --set ndt_c=0.1 --set ndt_mu=0.45 (model=ndt is implied).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include "core/analysis/fits.h"
#include "core/analysis/flux.h"
#include "core/analysis/profile_ops.h"
#include "core/job/spec.h"
#include "core/ndt/from_spec.h"
#include "core/ndt/solve.h"

namespace {

using namespace pileflow;

struct Fidelity {
  std::size_t cells;
  double time_step_s;
};

struct Timed {
  ndt::Solution solution;
  std::chrono::duration<double> wall{0.0};
};

Timed run(ndt::Problem problem, const Fidelity& fidelity) {
  problem.cells = fidelity.cells;
  problem.max_time_step_s = fidelity.time_step_s;
  const auto start = std::chrono::steady_clock::now();
  Timed out{ndt::solve(problem), {}};
  out.wall = std::chrono::steady_clock::now() - start;
  return out;
}

// Relative L2 error of h(r, t) over all frames and bins, each bin weighted by its measure
// (dr planar, r dr axisymmetric).
double relative_l2(const analysis::ProfileSeries& run, const analysis::ProfileSeries& reference) {
  double difference = 0.0, norm = 0.0;
  for (std::size_t k = 0; k < reference.h_mm.size(); ++k) {
    for (std::size_t i = 0; i < reference.grid.size; ++i) {
      const double w = reference.grid.geometry == analysis::Geometry::planar ? 1.0 : reference.grid.r(i);
      const double e = run.h_mm[k][i] - reference.h_mm[k][i];
      difference += w * e * e;
      norm += w * reference.h_mm[k][i] * reference.h_mm[k][i];
    }
  }
  return std::sqrt(difference / norm);
}

// c and mu from the SPEC §7 measurements (radii, t_n = 0.1 sqrt(2)^n s, flux window) and
// the free SPEC §8 fit.
analysis::FitResult fitted_law(const proto::JobSpec& spec, const analysis::ProfileSeries& series,
                               double v_vib_mm_s) {
  std::vector<analysis::TransportPoint> points;
  const double window = spec.flux_window_s();
  for (int n = 0;; ++n) {
    const double t = 0.1 * std::pow(std::sqrt(2.0), n);
    if (t + window > series.t_s.back() + 1e-9) break;
    const std::size_t before = analysis::nearest_frame(series.t_s, t);
    const std::size_t after = analysis::nearest_frame(series.t_s, t + window);
    for (double r : job::analysis_radii_mm(spec)) {
      const auto at = analysis::transport_at(series.grid, series.h_mm[before], series.h_mm[after],
                                             series.t_s[after] - series.t_s[before], r,
                                             spec.slope_half_window_mm());
      points.push_back({at.slope.slope, at.h_mm, at.v_bar_mm_s});
    }
  }
  analysis::NdtFitOptions options;
  options.v_vib_mm_s = v_vib_mm_s;
  options.min_h_mm = 2.0 * spec.grain_diameter_mm();
  return analysis::fit_ndt_free(points, options);
}

double parameter(const analysis::FitResult& fit, const std::string& name) {
  const auto* p = fit.ok ? fit.parameter(name) : nullptr;
  return p != nullptr ? p->value : std::nan("");
}

}  // namespace

int main(int argc, char** argv) try {
  std::string preset_name = "paper-2d";
  std::vector<std::string> assignments = {"ndt_c=0.1", "ndt_mu=0.45"};
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--preset") {
      preset_name = argv[i + 1];
    } else if (flag == "--set") {
      assignments.emplace_back(argv[i + 1]);
    } else {
      throw std::invalid_argument("unknown option " + flag + " (use --preset NAME, --set key=value)");
    }
  }
  proto::JobSpec spec = job::preset(preset_name);
  job::set_field(spec, "model", "ndt");
  for (const auto& a : assignments) job::apply_assignment(spec, a);
  job::validate(spec);
  const ndt::Problem problem = ndt::problem_from_spec(spec);

  const Fidelity finest{3200, 0.3125e-3};
  const Timed reference = run(problem, finest);
  std::printf("# continuum model, preset %s, dimension %u, c = %g, mu = %g, v_vib = %.4g mm/s, "
              "R = %g mm, %g s\n",
              preset_name.c_str(), spec.dimension(), spec.ndt_c(), spec.ndt_mu(),
              problem.law.v_vib_mm_s, spec.disk_radius_mm(), spec.duration_s());
  std::printf("# reference: %zu cells, dt %.3g ms, %.3f s wall\n", finest.cells,
              finest.time_step_s * 1e3, reference.wall.count());
  std::printf("| model | cells | dt (ms) | wall (ms) | L2 error h(r,t) | fitted c | fitted mu |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (std::size_t cells : {20, 40, 80, 160, 400, 800}) {
    for (double dt_ms : {20.0, 5.0, 1.25}) {
      const Timed t = run(problem, {cells, dt_ms * 1e-3});
      const auto fit = fitted_law(spec, t.solution.profiles, problem.law.v_vib_mm_s);
      std::printf("| ndt | %zu | %g | %.2f | %.3e | %.4f | %.4f |\n", cells, dt_ms,
                  t.wall.count() * 1e3, relative_l2(t.solution.profiles, reference.solution.profiles),
                  parameter(fit, "c"), parameter(fit, "mu"));
    }
  }
  return 0;
} catch (const std::exception& e) {
  std::cerr << "bench_speed_vs_error: " << e.what() << "\n";
  return 1;
}
