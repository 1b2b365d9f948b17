#pragma once
// The contact law of SPEC §3: linear spring-dashpot normal force (not clipped at zero)
// and a tangential spring with per-contact history, projected into the tangent plane and
// capped by Coulomb friction. A stateless function of an explicit geometry; the only
// state is the spring displacement the caller keeps for the life of the contact.
#include "core/dem/vec3.h"

namespace pileflow::dem {

struct ContactLaw {
  double normal_stiffness = 1e4;       // k_n, m g / d
  double tangential_stiffness = 1e4 * 2.0 / 7.0;  // k_t
  double normal_damping = 0.0;         // eta_n
  double friction = 0.8;               // mu_m
};

// eta_n and t_col for a pair of largest grains (reduced mass m/2), SPEC §3:
// eta_n = -ln(e) sqrt(2 m k_n) / sqrt(pi^2 + ln(e)^2), t_col = pi / sqrt(2 k_n/m - eta_n^2/m^2).
struct DerivedContact {
  ContactLaw law;
  double collision_time = 0.0;  // t_col
};
DerivedContact derive_contact_law(double normal_stiffness, double kt_over_kn, double friction,
                                  double restitution);

// The force itself is core/dem/contact_batch.h: one branch-free implementation that the
// force loop runs on SIMD batches of touching pairs and contact_force<S> on one pair.

}  // namespace pileflow::dem
