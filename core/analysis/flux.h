#pragma once
// Flux by mass conservation between two profiles (SPEC §7.3) and v_bar = q / h (§7.4).
#include <vector>

#include "core/analysis/frame.h"
#include "core/analysis/slope.h"

namespace pileflow::analysis {

// Gaps of NaN points (sensor dropouts) up to this length are bridged linearly inside the
// integral; a longer gap inside [0, r] makes the flux NaN.
inline constexpr double flux_max_gap_mm = 1.0;

// q(r) in mm²/s (volume per unit length per unit time crossing r, positive outward),
// signed form of SPEC §7.3:
//   axisymmetric: q = -(1/(r dt)) ∫_0^r [h_after - h_before] r' dr'
//   planar:       q = -(1/dt)     ∫_0^r [h_after - h_before] dx'
// The integrand is linear between grid points (integrated exactly); between r = 0 and the
// first grid point it is held at its first value. NaN when r is outside the grid or a gap
// is too long. Empty bins inside the grid's wall_radius_mm (a sector's post) change by 0:
// no material can be there, and none crosses the wall.
double flux_at(const ProfileGrid& grid, const std::vector<double>& h_before,
               const std::vector<double>& h_after, double dt_s, double r_mm);

// Everything SPEC §7.2–§7.4 gives at one point for the interval [t, t + dt]: h and the
// slope from the mean of the two profiles, q from their difference, v_bar = q / h.
struct TransportAt {
  double h_mm = 0.0;
  SlopeAt slope;
  double q_mm2_s = 0.0;
  double v_bar_mm_s = 0.0;
};
TransportAt transport_at(const ProfileGrid& grid, const std::vector<double>& h_before,
                         const std::vector<double>& h_after, double dt_s, double r_mm,
                         double slope_half_window_mm);

}  // namespace pileflow::analysis
