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

struct ContactGeometry {
  Vec3 normal;             // n = r_ij / |r_ij|, from j towards i
  double overlap = 0.0;    // delta >= 0
  Vec3 relative_velocity;  // v_i - v_j
  Vec3 spin_lever;         // (d_i/2) w_i + (d_j/2) w_j
};

struct ContactForce {
  Vec3 force_on_i;             // F_n + F_t; the force on j is its negative
  Vec3 normal_cross_tangential;  // n x F_t; torque on k is -(d_k/2) n x F_t for k = i, j
  bool sliding = false;
};

// Advances the spring displacement `spring` by one step dt and returns the force.
inline ContactForce contact_force(const ContactGeometry& g, Vec3& spring, const ContactLaw& law,
                                  double dt) {
  const Vec3& n = g.normal;
  const double normal_speed = dot(g.relative_velocity, n);
  // F_n = (k_n delta - eta_n v_n) n, unclipped (SPEC §3).
  const double normal_force = law.normal_stiffness * g.overlap - law.normal_damping * normal_speed;
  // v_t = v_ij - v_n n - ((d_i/2) w_i + (d_j/2) w_j) x n
  const Vec3 tangential_velocity =
      g.relative_velocity - normal_speed * n - cross(g.spin_lever, n);
  // Stick: u += v_t dt, then project into the tangent plane keeping its length.
  spring += tangential_velocity * dt;
  const double length2 = dot(spring, spring);
  if (length2 > 0.0) {
    const double length = std::sqrt(length2);
    spring -= dot(spring, n) * n;
    const double projected = norm(spring);
    if (projected > 0.0) spring *= length / projected;
  }
  // Coulomb cap: k_t |u| >= mu |F_n| slides with the spring rescaled to mu |F_n| / k_t.
  ContactForce out;
  const double cap = law.friction * std::fabs(normal_force);
  const double spring_length = norm(spring);
  if (law.tangential_stiffness * spring_length >= cap) {
    out.sliding = true;
    const double target = cap / law.tangential_stiffness;
    if (spring_length > 0.0) spring *= target / spring_length;
  }
  const Vec3 tangential_force = -law.tangential_stiffness * spring;
  out.force_on_i = normal_force * n + tangential_force;
  out.normal_cross_tangential = cross(n, tangential_force);
  return out;
}

}  // namespace pileflow::dem
