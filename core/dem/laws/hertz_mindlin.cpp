#include "core/dem/laws/hertz_mindlin.h"

#include <cmath>
#include <cstdio>
#include <numbers>

namespace pileflow::dem {

ScaleFreeImpact hertz_scale_free_impact(double alpha) {
  // Classical RK4 on (y, y'). The contact ends where y crosses zero again; the crossing is
  // placed by linear interpolation within the last step. The y^(1/4) term is not smooth
  // at y = 0, which limits the order there, not the result: the elastic case gives
  // restitution 1 - 6e-12 and the closed-form duration to 1e-10 at this step.
  constexpr double h = 1e-4;
  constexpr double give_up = 200.0;  // about 60 elastic contact times: stuck
  const auto acceleration = [alpha](double y, double v) {
    const double positive = y > 0.0 ? y : 0.0;
    return -alpha * std::sqrt(std::sqrt(positive)) * v - positive * std::sqrt(positive);
  };
  double y = 0.0, v = 1.0, t = 0.0;
  while (t < give_up) {
    const double k1y = v, k1v = acceleration(y, v);
    const double k2y = v + 0.5 * h * k1v, k2v = acceleration(y + 0.5 * h * k1y, v + 0.5 * h * k1v);
    const double k3y = v + 0.5 * h * k2v, k3v = acceleration(y + 0.5 * h * k2y, v + 0.5 * h * k2v);
    const double k4y = v + h * k3v, k4v = acceleration(y + h * k3y, v + h * k3v);
    const double y_next = y + h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
    const double v_next = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    if (t > 0.0 && y_next <= 0.0) {
      const double f = y / (y - y_next);
      return {t + f * h, -(v + f * (v_next - v))};
    }
    y = y_next;
    v = v_next;
    t += h;
  }
  return {give_up, 0.0};
}

double hertz_damping_ratio(double restitution) {
  const double log_e = std::log(restitution);
  const double pi = std::numbers::pi;
  return std::sqrt(5.0) * -log_e / std::sqrt(pi * pi + log_e * log_e);
}

HertzMindlinLaw HertzMindlinLaw::derive(const ContactParameters& p) {
  const double nu = p.poisson_ratio;
  const double e_star = p.youngs_modulus / (2.0 * (1.0 - nu * nu));
  const double g_star = p.youngs_modulus / (4.0 * (1.0 + nu) * (2.0 - nu));
  HertzMindlinLaw law;
  law.normal_factor = 4.0 / 3.0 * e_star;
  law.tangential_factor = 8.0 * g_star;
  law.damping_ratio = hertz_damping_ratio(p.restitution);
  law.friction = p.friction;
  // Two largest grains (d = 1, m = 1: R* = 1/4, m* = 1/2) meeting at speed v0 = 1:
  // T = (m* / (K sqrt(v0)))^(2/5) with K = (4/3) E* sqrt(R*).
  const double stiffness = law.normal_factor * std::sqrt(0.25);
  const double time_unit = std::pow(0.5 / stiffness, 0.4);
  law.collision_time = hertz_scale_free_impact(law.damping_ratio).duration * time_unit;
  return law;
}

std::optional<ContactError> HertzMindlinLaw::check(const ContactParameters& p, bool scene_keys) {
  if (p.restitution < kMinimumHertzRestitution) {
    char value[32], allowed[64];
    std::snprintf(value, sizeof value, "%.9g", p.restitution);
    std::snprintf(allowed, sizeof allowed, "[%g, 1] with the hertz_mindlin law", kMinimumHertzRestitution);
    return ContactError{contact_parameter::restitution.*(scene_keys ? &ContactParameter::scene_key
                                                                     : &ContactParameter::spec_field),
                        value, allowed};
  }
  return std::nullopt;
}

}  // namespace pileflow::dem
