#pragma once
// The vibrating floor of SPEC §5: z_b(t) = a(t) sin(omega (t - phase_origin)), with the
// amplitude a(t) ramping linearly from 0 to A over [ramp_start, ramp_start + ramp_duration].
#include <algorithm>
#include <cmath>

namespace pileflow::dem {

struct FloorMotion {
  double amplitude = 0.0;          // A, core units
  double angular_frequency = 0.0;  // 2 pi f, core units
  double ramp_start = 0.0;
  double ramp_duration = 0.0;
  double phase_origin = 0.0;

  double ramp_fraction(double t) const {
    if (t <= ramp_start) return 0.0;
    if (ramp_duration <= 0.0 || t >= ramp_start + ramp_duration) return 1.0;
    return (t - ramp_start) / ramp_duration;
  }
  double amplitude_at(double t) const { return amplitude * ramp_fraction(t); }
  double height(double t) const {
    return amplitude_at(t) * std::sin(angular_frequency * (t - phase_origin));
  }
  // dz_b/dt: the ramp's slope times the sine plus the oscillation's own velocity.
  double velocity(double t) const {
    const double phase = angular_frequency * (t - phase_origin);
    const bool ramping = ramp_duration > 0.0 && t > ramp_start && t < ramp_start + ramp_duration;
    const double ramp_rate = ramping ? amplitude / ramp_duration : 0.0;
    return ramp_rate * std::sin(phase) + amplitude_at(t) * angular_frequency * std::cos(phase);
  }
  // Largest distance a floor grain can move from any point of its path to any other.
  double max_excursion() const { return 2.0 * std::fabs(amplitude); }
};

}  // namespace pileflow::dem
