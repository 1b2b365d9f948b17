#pragma once
// The NDT transport law (SPEC §8, §10): the depth-averaged velocity of the flowing pile
// as a function of the local slope s = |grad h|,
//
//     v_bar(s) = (c v_vib / mu^2) * s / (1 - (s/mu)^2),
//
// directed downslope. The law diverges at s = mu and has no meaning above it (SPEC §8
// admits only s < mu), so above s_cap = (1 - cap_margin) * mu it is continued by its
// tangent at s_cap. The continuation keeps v_bar finite, increasing and convex, which is
// what the monotonicity argument of the implicit scheme needs (docs/ndt.md); below s_cap
// the law is exactly the SPEC's.

namespace pileflow::ndt {

struct TransportLaw {
  double c = 0.0;            // dimensionless NDT coefficient (SPEC §8)
  double mu = 0.0;           // slope at which the law diverges (SPEC §8)
  double v_vib_mm_s = 0.0;   // A * 2 pi f (SPEC §5)
  double cap_margin = 1e-3;  // s_cap = (1 - cap_margin) * mu

  // c v_vib / mu^2 in mm/s: v_bar ~ mobility * s for s << mu.
  double mobility_mm_s() const { return c * v_vib_mm_s / (mu * mu); }
  double slope_cap() const { return (1.0 - cap_margin) * mu; }

  // v_bar(s) in mm/s for s >= 0 (tangent continuation above slope_cap()).
  double velocity(double slope) const;
  // d v_bar / d s in mm/s.
  double velocity_derivative(double slope) const;
};

}  // namespace pileflow::ndt
