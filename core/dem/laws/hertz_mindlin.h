#pragma once
// Hertz-Mindlin with no slip (docs/physics.md, "Contact laws"). For two grains of
// diameters d_i, d_j and masses m_i, m_j, with R* = d_i d_j / (2 (d_i + d_j)),
// m* = m_i m_j / (m_i + m_j), E* = E / (2 (1 - nu^2)) and G* = E / (4 (1 + nu)(2 - nu))
// (one material):
//   F_n = (4/3) E* sqrt(R*) delta^(3/2) - alpha sqrt(m* K) delta^(1/4) v_n,  K = (4/3) E* sqrt(R*),
//   k_t = 8 G* sqrt(R* delta),
// the tangential spring carrying the same history, projection and Coulomb cap as the
// linear law. The damping has the form that makes the restitution independent of the
// impact speed (the equation of the overlap is then scale free); alpha is chosen so that
// the restitution is exactly the requested e, by solving that scale-free equation once
// (hertz_mindlin.cpp). The step is a fraction of the collision time of two largest grains
// meeting at the reference speed sqrt(g d) (1 in core units); t_col scales as v^(-1/5).
#include <array>
#include <cmath>
#include <optional>

#include "core/dem/contact_parameters.h"
#include "core/dem/lanes.h"
#include "core/dem/vec3.h"

namespace pileflow::dem {

// Below this restitution the unclipped damped Hertz contact no longer lets go of itself
// in a reasonable time (at e = 0.002 it lasts four times the elastic contact).
inline constexpr double kMinimumHertzRestitution = 0.05;

// The scale-free overlap equation y'' = -alpha y^(1/4) y' - y^(3/2), y(0) = 0, y'(0) = 1
// (time in units of T = (m* / (K sqrt(v0)))^(2/5), overlap in v0 T): the duration until
// y = 0 again and the restitution -y'(end). Elastic (alpha = 0): duration
// 2 (5/4)^(2/5) sqrt(pi) Gamma(7/5) / Gamma(9/10) = 3.2181.
struct ScaleFreeImpact {
  double duration, restitution;
};
ScaleFreeImpact hertz_scale_free_impact(double alpha);
// The alpha that gives restitution e: sqrt(5) (-ln e) / sqrt(pi^2 + ln^2 e).
double hertz_damping_ratio(double restitution);

struct HertzMindlinLaw {
  static constexpr proto::ContactLaw kId = proto::CONTACT_LAW_HERTZ_MINDLIN;
  static constexpr std::string_view kName = "hertz_mindlin";
  static constexpr std::array<const ContactParameter*, 4> kParameters{
      &contact_parameter::youngs_modulus, &contact_parameter::poisson_ratio, &contact_parameter::friction,
      &contact_parameter::restitution};
  // Per pair: sqrt(R*) and the damping coefficient alpha sqrt(m* K).
  static constexpr std::size_t kPairConstants = 2;

  double normal_factor = 0.0;      // (4/3) E*
  double tangential_factor = 0.0;  // 8 G*
  double damping_ratio = 0.0;      // alpha
  double friction = 0.8;
  double collision_time = 0.0;     // two largest grains at impact speed 1

  static HertzMindlinLaw derive(const ContactParameters& p);
  static std::optional<ContactError> check(const ContactParameters& p, bool scene_keys);

  static double reduced_radius(double d_i, double d_j) { return d_i * d_j / (2.0 * (d_i + d_j)); }

  void pair_constants(double d_i, double d_j, double inverse_mass_i, double inverse_mass_j, double* out) const {
    const double root_radius = std::sqrt(reduced_radius(d_i, d_j));
    const double reduced_mass = 1.0 / (inverse_mass_i + inverse_mass_j);
    out[0] = root_radius;
    out[1] = damping_ratio * std::sqrt(reduced_mass * normal_factor * root_radius);
  }

  template <class T>
  [[gnu::always_inline]] NormalResponse<T, T> respond(const T& overlap, const T& normal_speed,
                                                      const std::array<T, kPairConstants>& pair) const {
    using std::sqrt;
    // A touching pair has overlap >= 0 up to rounding; padded lanes have -1.
    const T root = sqrt(choose(overlap > 0.0, overlap, T(0.0)));  // delta^(1/2)
    const T contact_radius = pair[0] * root;                        // sqrt(R* delta)
    return {normal_factor * contact_radius * overlap - pair[1] * sqrt(root) * normal_speed,
            tangential_factor * contact_radius};
  }

  // (2/5) K delta^(5/2) + (1/2) k_t(delta) |u|^2.
  double elastic_energy(double overlap, const Vec3& spring, double d_i, double d_j) const {
    const double contact_radius = std::sqrt(reduced_radius(d_i, d_j) * overlap);
    return 0.4 * normal_factor * contact_radius * overlap * overlap +
           0.5 * tangential_factor * contact_radius * dot(spring, spring);
  }
};

}  // namespace pileflow::dem
