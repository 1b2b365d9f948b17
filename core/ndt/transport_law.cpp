#include "core/ndt/transport_law.h"

namespace pileflow::ndt {
namespace {

// SPEC §8: v_bar = K s / (1 - (s/mu)^2) with K = c v_vib / mu^2, for s < mu.
double law(double k, double mu, double s) {
  const double x = s / mu;
  return k * s / (1.0 - x * x);
}

// d/ds of law(): K (1 + x^2) / (1 - x^2)^2.
double law_derivative(double k, double mu, double s) {
  const double x = s / mu;
  const double denominator = 1.0 - x * x;
  return k * (1.0 + x * x) / (denominator * denominator);
}

}  // namespace

double TransportLaw::velocity(double slope) const {
  const double k = mobility_mm_s();
  const double cap = slope_cap();
  if (slope <= cap) return law(k, mu, slope);
  return law(k, mu, cap) + law_derivative(k, mu, cap) * (slope - cap);
}

double TransportLaw::velocity_derivative(double slope) const {
  return law_derivative(mobility_mm_s(), mu, slope <= slope_cap() ? slope : slope_cap());
}

}  // namespace pileflow::ndt
