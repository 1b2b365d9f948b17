#include "core/ndt/implicit_step.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace pileflow::ndt {

ImplicitStep::ImplicitStep(const Mesh& mesh, const TransportLaw& law, NewtonSettings settings)
    : mesh_(mesh), law_(law), settings_(settings), jacobian_(mesh.cells) {
  for (Iterate* it : {&current_, &candidate_}) {
    it->h.resize(mesh.cells);
    it->q.resize(mesh.cells + 1);
    it->r.value.resize(mesh.cells);
  }
}

void ImplicitStep::evaluate(Iterate& it, const std::vector<double>& h_old, double dt) const {
  const std::size_t n = mesh_.cells;
  const double dr = mesh_.spacing_mm();
  const auto& h = it.h;
  it.q[0] = FaceFlux{};
  for (std::size_t f = 1; f < n; ++f) it.q[f] = interior_face_flux(law_, h[f - 1], h[f], dr);
  it.q[n] = edge_face_flux(law_, h[n - 1], dr);
  Residual& r = it.r;
  r.max_abs = r.sum_squares = r.flux_scale = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double inflow = mesh_.face_weight(i) * it.q[i].flux;
    const double outflow = mesh_.face_weight(i + 1) * it.q[i + 1].flux;
    const double scale = dt / mesh_.cell_measure(i);
    const double value = h[i] - h_old[i] + scale * (outflow - inflow);
    r.value[i] = value;
    r.max_abs = std::max(r.max_abs, std::abs(value));
    r.sum_squares += value * value;
    r.flux_scale = std::max(r.flux_scale, scale * (std::abs(outflow) + std::abs(inflow)));
  }
}

void ImplicitStep::fill_jacobian(const std::vector<FaceFlux>& q, double dt) {
  const std::size_t n = mesh_.cells;
  for (std::size_t i = 0; i < n; ++i) {
    const double scale = dt / mesh_.cell_measure(i);
    const double w_in = mesh_.face_weight(i);
    const double w_out = mesh_.face_weight(i + 1);
    jacobian_.diagonal[i] = 1.0 + scale * (w_out * q[i + 1].d_inner - w_in * q[i].d_outer);
    jacobian_.lower[i] = i > 0 ? -scale * w_in * q[i].d_inner : 0.0;
    jacobian_.upper[i] = i + 1 < n ? scale * w_out * q[i + 1].d_outer : 0.0;
  }
}

std::optional<StepOutcome> ImplicitStep::advance(std::vector<double>& h, double dt) {
  assert(h.size() == mesh_.cells && dt > 0.0);
  h_old_ = h;
  const double height_scale = std::max(*std::max_element(h_old_.begin(), h_old_.end()), 1e-300);

  current_.h = h_old_;
  evaluate(current_, h_old_, dt);
  StepOutcome outcome;
  bool converged = false;
  for (int iteration = 0; iteration <= settings_.max_iterations; ++iteration) {
    outcome.newton_iterations = iteration;
    const double tolerance = settings_.tolerance * (height_scale + current_.r.flux_scale);
    if (current_.r.max_abs <= tolerance) {
      converged = true;
      break;
    }
    fill_jacobian(current_.q, dt);
    newton_step_ = current_.r.value;
    solve_tridiagonal(jacobian_, newton_step_, elimination_);  // J step = r: h -= step
    // Backtracking on |residual|^2, iterates kept non-negative (the solution is, by
    // monotonicity).
    bool accepted = false;
    for (double lambda = 1.0; lambda > 1e-8; lambda *= 0.5) {
      for (std::size_t i = 0; i < mesh_.cells; ++i) {
        candidate_.h[i] = std::max(current_.h[i] - lambda * newton_step_[i], 0.0);
      }
      evaluate(candidate_, h_old_, dt);
      if (candidate_.r.sum_squares <= (1.0 - 1e-4 * lambda) * current_.r.sum_squares) {
        std::swap(current_, candidate_);
        accepted = true;
        break;
      }
    }
    if (!accepted) {
      // Stalled on round-off in the stiff (near-mu) flux terms: accept a residual close to
      // the tolerance; anything larger is a real failure and the step is shortened.
      converged = current_.r.max_abs <= settings_.stall_factor * tolerance;
      break;
    }
  }
  if (!converged) return std::nullopt;

  // Conservative update from the fluxes of the Newton solution.
  const auto& q = current_.q;
  for (std::size_t i = 0; i < mesh_.cells; ++i) {
    const double net = mesh_.face_weight(i + 1) * q[i + 1].flux - mesh_.face_weight(i) * q[i].flux;
    h[i] = h_old_[i] - dt * net / mesh_.cell_measure(i);
  }
  outcome.outflow_volume = mesh_.volume_factor() * dt * mesh_.face_weight(mesh_.cells) * q[mesh_.cells].flux;
  return outcome;
}

}  // namespace pileflow::ndt
