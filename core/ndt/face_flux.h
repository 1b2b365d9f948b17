#pragma once
// Discrete flux q = h v_bar(|grad h|) through one face of the mesh (SPEC §10), positive
// outward, with its derivatives with respect to the heights of the two adjacent cells
// (for the Newton Jacobian).
//
// Interior face between cells inner and outer, spacing dr:
//     sigma = (h_inner - h_outer) / dr,   q = (h_inner + h_outer)/2 * sign(sigma) v_bar(|sigma|).
// For v_bar increasing and convex with v_bar(0) = 0 and h >= 0, q is non-decreasing in
// h_inner and non-increasing in h_outer (docs/ndt.md), which makes the implicit scheme
// monotone.
//
// Disk edge (free outflow over a cliff): the height beyond the edge is zero, the last
// cell centre is dr/2 inside it, so sigma = 2 h_last / dr and q = h_last/2 v_bar(sigma) >= 0:
// grains leave, nothing comes back.
#include "core/ndt/transport_law.h"

namespace pileflow::ndt {

struct FaceFlux {
  double flux = 0.0;     // mm^2/s, positive outward
  double d_inner = 0.0;  // d flux / d h_inner, 1/s
  double d_outer = 0.0;  // d flux / d h_outer, 1/s
};

FaceFlux interior_face_flux(const TransportLaw& law, double h_inner, double h_outer,
                            double spacing_mm);

FaceFlux edge_face_flux(const TransportLaw& law, double h_last, double spacing_mm);

}  // namespace pileflow::ndt
