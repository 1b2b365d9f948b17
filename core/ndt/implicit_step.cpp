#include "core/ndt/implicit_step.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "core/ndt/face_flux.h"
#include "core/ndt/tridiagonal.h"

namespace pileflow::ndt {
namespace {

// Face fluxes of a state: entry f is face f (0: centre, zero flux; n: disk edge).
std::vector<FaceFlux> face_fluxes(const Mesh& mesh, const TransportLaw& law,
                                  const std::vector<double>& h) {
  const std::size_t n = mesh.cells;
  const double dr = mesh.spacing_mm();
  std::vector<FaceFlux> q(n + 1);
  for (std::size_t f = 1; f < n; ++f) q[f] = interior_face_flux(law, h[f - 1], h[f], dr);
  q[n] = edge_face_flux(law, h[n - 1], dr);
  return q;
}

struct Residual {
  std::vector<double> value;  // h - h_old + dt div q
  double max_abs = 0.0;
  double sum_squares = 0.0;
  double flux_scale = 0.0;  // largest dt |w q| / measure seen, for the tolerance
};

Residual residual(const Mesh& mesh, const std::vector<FaceFlux>& q, const std::vector<double>& h,
                  const std::vector<double>& h_old, double dt) {
  Residual out;
  out.value.resize(mesh.cells);
  for (std::size_t i = 0; i < mesh.cells; ++i) {
    const double inflow = mesh.face_weight(i) * q[i].flux;
    const double outflow = mesh.face_weight(i + 1) * q[i + 1].flux;
    const double scale = dt / mesh.cell_measure(i);
    const double r = h[i] - h_old[i] + scale * (outflow - inflow);
    out.value[i] = r;
    out.max_abs = std::max(out.max_abs, std::abs(r));
    out.sum_squares += r * r;
    out.flux_scale = std::max(out.flux_scale, scale * (std::abs(outflow) + std::abs(inflow)));
  }
  return out;
}

Tridiagonal jacobian(const Mesh& mesh, const std::vector<FaceFlux>& q, double dt) {
  const std::size_t n = mesh.cells;
  Tridiagonal j(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double scale = dt / mesh.cell_measure(i);
    const double w_in = mesh.face_weight(i);
    const double w_out = mesh.face_weight(i + 1);
    j.diagonal[i] = 1.0 + scale * (w_out * q[i + 1].d_inner - w_in * q[i].d_outer);
    if (i > 0) j.lower[i] = -scale * w_in * q[i].d_inner;
    if (i + 1 < n) j.upper[i] = scale * w_out * q[i + 1].d_outer;
  }
  return j;
}

}  // namespace

ImplicitStep::ImplicitStep(const Mesh& mesh, const TransportLaw& law, NewtonSettings settings)
    : mesh_(mesh), law_(law), settings_(settings) {}

std::vector<double> ImplicitStep::rate_of_change(const std::vector<double>& h) const {
  const auto q = face_fluxes(mesh_, law_, h);
  std::vector<double> rate(mesh_.cells);
  for (std::size_t i = 0; i < mesh_.cells; ++i) {
    rate[i] = (mesh_.face_weight(i) * q[i].flux - mesh_.face_weight(i + 1) * q[i + 1].flux) /
              mesh_.cell_measure(i);
  }
  return rate;
}

std::optional<StepOutcome> ImplicitStep::advance(std::vector<double>& h, double dt) const {
  assert(h.size() == mesh_.cells && dt > 0.0);
  const std::vector<double> h_old = h;
  const double height_scale =
      std::max(*std::max_element(h_old.begin(), h_old.end()), 1e-300);

  std::vector<double> trial = h_old;
  auto q = face_fluxes(mesh_, law_, trial);
  Residual r = residual(mesh_, q, trial, h_old, dt);
  StepOutcome outcome;
  bool converged = false;
  for (int iteration = 0; iteration <= settings_.max_iterations; ++iteration) {
    outcome.newton_iterations = iteration;
    const double tolerance = settings_.tolerance * (height_scale + r.flux_scale);
    if (r.max_abs <= tolerance) {
      converged = true;
      break;
    }
    std::vector<double> minus_r = r.value;
    for (double& v : minus_r) v = -v;
    const std::vector<double> step = solve_tridiagonal(jacobian(mesh_, q, dt), std::move(minus_r));
    // Backtracking on |residual|^2, iterates kept non-negative (the solution is, by
    // monotonicity).
    bool accepted = false;
    for (double lambda = 1.0; lambda > 1e-8; lambda *= 0.5) {
      std::vector<double> candidate(trial.size());
      for (std::size_t i = 0; i < trial.size(); ++i) {
        candidate[i] = std::max(trial[i] + lambda * step[i], 0.0);
      }
      auto q_candidate = face_fluxes(mesh_, law_, candidate);
      Residual r_candidate = residual(mesh_, q_candidate, candidate, h_old, dt);
      if (r_candidate.sum_squares <= (1.0 - 1e-4 * lambda) * r.sum_squares) {
        trial = std::move(candidate);
        q = std::move(q_candidate);
        r = std::move(r_candidate);
        accepted = true;
        break;
      }
    }
    if (!accepted) {
      // Stalled on round-off in the stiff (near-mu) flux terms: accept a residual close to
      // the tolerance; anything larger is a real failure and the step is shortened.
      converged = r.max_abs <= settings_.stall_factor * tolerance;
      break;
    }
  }
  if (!converged) return std::nullopt;

  // Conservative update from the fluxes of the Newton solution.
  for (std::size_t i = 0; i < mesh_.cells; ++i) {
    const double net = mesh_.face_weight(i + 1) * q[i + 1].flux - mesh_.face_weight(i) * q[i].flux;
    h[i] = h_old[i] - dt * net / mesh_.cell_measure(i);
  }
  outcome.outflow_volume =
      mesh_.volume_factor() * dt * mesh_.face_weight(mesh_.cells) * q[mesh_.cells].flux;
  return outcome;
}

}  // namespace pileflow::ndt
