#pragma once
// The linear law of SPEC §3: a spring-dashpot normal force, not clipped at zero,
// F_n = k_n delta - eta_n v_n, and a tangential spring of constant stiffness k_t.
// eta_n gives the restitution e to two largest grains (reduced mass m/2):
// eta_n = -ln(e) sqrt(2 m k_n) / sqrt(pi^2 + ln(e)^2), t_col = pi / sqrt(2 k_n/m - eta_n^2/m^2).
#include <array>
#include <cmath>
#include <numbers>
#include <optional>

#include "core/dem/contact_parameters.h"
#include "core/dem/lanes.h"
#include "core/dem/vec3.h"

namespace pileflow::dem {

struct LinearLaw {
  static constexpr proto::ContactLaw kId = proto::CONTACT_LAW_LINEAR;
  static constexpr std::string_view kName = "linear";
  static constexpr std::array<const ContactParameter*, 4> kParameters{
      &contact_parameter::normal_stiffness, &contact_parameter::stiffness_ratio, &contact_parameter::friction,
      &contact_parameter::restitution};
  static constexpr std::size_t kPairConstants = 0;

  double normal_stiffness = 1e4;                  // k_n
  double tangential_stiffness = 1e4 * 2.0 / 7.0;  // k_t
  double normal_damping = 0.0;                    // eta_n
  double friction = 0.8;                          // mu_m
  double collision_time = 0.0;                    // t_col of two largest grains

  static LinearLaw derive(const ContactParameters& p) {
    constexpr double mass = 1.0;  // largest grain; the pair's reduced mass is mass / 2
    const double pi = std::numbers::pi;
    const double log_e = std::log(p.restitution);
    LinearLaw law;
    law.normal_stiffness = p.normal_stiffness;
    law.tangential_stiffness = p.stiffness_ratio * p.normal_stiffness;
    law.friction = p.friction;
    law.normal_damping = -log_e * std::sqrt(2.0 * mass * p.normal_stiffness) / std::sqrt(pi * pi + log_e * log_e);
    const double eta = law.normal_damping;
    law.collision_time = pi / std::sqrt(2.0 * p.normal_stiffness / mass - eta * eta / (mass * mass));
    return law;
  }
  // Nothing beyond the parameters' own ranges.
  static std::optional<ContactError> check(const ContactParameters&, bool) { return std::nullopt; }

  void pair_constants(double, double, double, double, double*) const {}

  template <class T>
  [[gnu::always_inline]] NormalResponse<T, double> respond(const T& overlap, const T& normal_speed,
                                                           const std::array<T, kPairConstants>&) const {
    return {normal_stiffness * overlap - normal_damping * normal_speed, tangential_stiffness};
  }

  // (1/2) k_n delta^2 + (1/2) k_t |u|^2.
  double elastic_energy(double overlap, const Vec3& spring, double, double) const {
    return 0.5 * normal_stiffness * overlap * overlap + 0.5 * tangential_stiffness * dot(spring, spring);
  }
};

}  // namespace pileflow::dem
