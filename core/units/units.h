#pragma once
// Conversion between laboratory units (mm, g, s) and the core's dimensionless units
// (largest grain diameter d = 1, its mass m = 1, gravity g = 1; time unit sqrt(d/g)).
// SPEC §1. This is the only place where the two systems meet.
#include <cmath>

namespace pileflow::units {

struct LabScale {
  double diameter_mm = 0.5;       // d
  double mass_g = 2.5e-4;         // m
  double gravity_mm_s2 = 9800.0;  // g

  double time_s() const { return std::sqrt(diameter_mm / gravity_mm_s2); }
  double velocity_mm_s() const { return std::sqrt(diameter_mm * gravity_mm_s2); }

  double length_to_core(double mm) const { return mm / diameter_mm; }
  double length_to_lab(double core) const { return core * diameter_mm; }
  double time_to_core(double s) const { return s / time_s(); }
  double time_to_lab(double core) const { return core * time_s(); }
  double velocity_to_core(double mm_s) const { return mm_s / velocity_mm_s(); }
  double velocity_to_lab(double core) const { return core * velocity_mm_s(); }
  double frequency_to_core(double hz) const { return hz * time_s(); }
};

}  // namespace pileflow::units
