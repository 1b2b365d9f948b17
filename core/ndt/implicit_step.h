#pragma once
// One backward-Euler step of the continuum model (SPEC §10) on a finite-volume mesh:
//
//     measure_i (h_i - h_i^old) / dt = w_in q_in(h) - w_out q_out(h),
//
// solved for h by Newton's method with a tridiagonal Jacobian and a backtracking line
// search. The face fluxes are monotone (face_flux.h), so the backward-Euler map is
// monotone and keeps h >= 0 for any step length; docs/ndt.md gives the argument.
//
// Conservation: with h* the Newton solution, the new state is written as the explicit
// conservative update h = h^old - dt div q(h*). The volume change then equals minus the
// edge outflow dt w_edge q_edge(h*) to round-off, whatever the Newton tolerance; h
// differs from h* by the final residual.
#include <optional>
#include <vector>

#include "core/ndt/face_flux.h"
#include "core/ndt/mesh.h"
#include "core/ndt/transport_law.h"
#include "core/ndt/tridiagonal.h"

namespace pileflow::ndt {

struct NewtonSettings {
  // Converged when max |residual| <= tolerance * (height scale + largest flux term
  // dt |w q| / measure). The round-off floor of the residual is about 1e-12 of that sum
  // when slopes sit near mu.
  double tolerance = 1e-10;
  // When the line search can no longer reduce the residual, a residual within this
  // factor of the tolerance is accepted.
  double stall_factor = 100.0;
  int max_iterations = 60;
};

struct StepOutcome {
  int newton_iterations = 0;
  double outflow_volume = 0.0;  // volume that left over the disk edge during the step
};

class ImplicitStep {
 public:
  ImplicitStep(const Mesh& mesh, const TransportLaw& law, NewtonSettings settings = {});

  // Advances h by dt_s. Returns nullopt, leaving h unchanged, when Newton did not converge
  // (the caller shortens the step). Not const: it reuses its work arrays.
  std::optional<StepOutcome> advance(std::vector<double>& h, double dt_s);

 private:
  // The residual h - h_old + dt div q(h) of one Newton iterate.
  struct Residual {
    std::vector<double> value;
    double max_abs = 0.0;
    double sum_squares = 0.0;
    double flux_scale = 0.0;  // largest dt |w q| / measure, for the tolerance
  };
  struct Iterate {
    std::vector<double> h;
    std::vector<FaceFlux> q;  // entry f is face f (0: centre, zero flux; n: disk edge)
    Residual r;
  };

  void evaluate(Iterate& it, const std::vector<double>& h_old, double dt) const;
  void fill_jacobian(const std::vector<FaceFlux>& q, double dt);

  Mesh mesh_;
  TransportLaw law_;
  NewtonSettings settings_;
  // Work arrays, sized once.
  Iterate current_, candidate_;
  std::vector<double> h_old_, newton_step_, elimination_;
  Tridiagonal jacobian_;
};

}  // namespace pileflow::ndt
