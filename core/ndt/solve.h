#pragma once
// The continuum model's entry point (SPEC §10): relaxes an initial pile under
// dh/dt = -div(h v_bar(|grad h|)) and samples it like a DEM job.
//
// Scheme: cell-centred finite volumes, centred face fluxes (second order in space),
// backward Euler in time (first order) solved by Newton with a tridiagonal Jacobian.
// Stability as s -> mu: the step is implicit and the discrete flux is monotone, so every
// step is unconditionally stable and keeps h >= 0; slopes that reach (1 - cap_margin) mu
// see the tangent continuation of the law (transport_law.h), which keeps the flux finite
// and drives them back below mu within a step. Boundaries: zero flux at the centre
// (symmetry); free outflow over the disk edge, where the height beyond the edge is zero
// (face_flux.h). Volume is conserved to round-off apart from the tracked outflow.
// docs/ndt.md has the derivation.
#include <functional>

#include "core/ndt/problem.h"

namespace pileflow::ndt {

using ProgressCallback = std::function<void(const SolveProgress&)>;

// Runs the problem. progress (may be empty) is called after every output frame; it may
// throw to abandon the run. Throws std::invalid_argument for an unusable problem and
// std::runtime_error if Newton fails even on a step shortened 2^20 times.
Solution solve(const Problem& problem, const ProgressCallback& progress = {});

}  // namespace pileflow::ndt
