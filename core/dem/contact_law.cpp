#include "core/dem/contact_law.h"

#include <numbers>

namespace pileflow::dem {

DerivedContact derive_contact_law(double normal_stiffness, double kt_over_kn, double friction,
                                  double restitution) {
  constexpr double mass = 1.0;  // largest grain; the pair's reduced mass is mass / 2
  const double pi = std::numbers::pi;
  const double log_e = std::log(restitution);
  DerivedContact out;
  out.law.normal_stiffness = normal_stiffness;
  out.law.tangential_stiffness = kt_over_kn * normal_stiffness;
  out.law.friction = friction;
  out.law.normal_damping =
      -log_e * std::sqrt(2.0 * mass * normal_stiffness) / std::sqrt(pi * pi + log_e * log_e);
  const double eta = out.law.normal_damping;
  out.collision_time = pi / std::sqrt(2.0 * normal_stiffness / mass - eta * eta / (mass * mass));
  return out;
}

}  // namespace pileflow::dem
