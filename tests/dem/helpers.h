#pragma once
// Small builders for DEM verification tests.
#include <cmath>
#include <numbers>

#include "core/dem/contact_law.h"
#include "core/dem/world.h"

namespace pileflow::dem::testing {

// The linear law (SPEC §3) with these parameters and its derived constants.
inline LinearLaw linear_law(double k_n, double kt_over_kn, double mu, double e) {
  ContactParameters p;
  p.normal_stiffness = k_n;
  p.stiffness_ratio = kt_over_kn;
  p.friction = mu;
  p.restitution = e;
  return LinearLaw::derive(p);
}

inline WorldConfig config(int dimension, double k_n, double kt_over_kn, double mu, double e,
                          double dt_fraction, double gravity = 0.0) {
  const LinearLaw law = linear_law(k_n, kt_over_kn, mu, e);
  WorldConfig w;
  w.dimension = dimension;
  w.law = law;
  w.dt = law.collision_time / dt_fraction;
  w.gravity = gravity;
  return w;
}

inline std::size_t index_of(const World& world, std::uint64_t id) {
  const auto& ids = world.grains().id;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] == id) return i;
  }
  return ids.size();
}

inline Vec3 position(const World& w, std::uint64_t id) { return w.grains().position[index_of(w, id)]; }
inline Vec3 velocity(const World& w, std::uint64_t id) { return w.grains().velocity[index_of(w, id)]; }
inline Vec3 spin(const World& w, std::uint64_t id) { return w.grains().spin[index_of(w, id)]; }

// The damped linear oscillator of a normal impact with reduced mass m_eff:
// delta(t) = (v0/omega) e^{-gamma t} sin(omega t), omega^2 = k/m_eff - gamma^2,
// gamma = eta / (2 m_eff). Contact ends at t = pi/omega (the unclipped force), and the
// restitution is e = exp(-gamma pi / omega) (SPEC §3 with m_eff = m/2).
struct Oscillator {
  double omega, gamma;
  Oscillator(double k, double eta, double m_eff)
      : omega(std::sqrt(k / m_eff - (eta / (2 * m_eff)) * (eta / (2 * m_eff)))), gamma(eta / (2 * m_eff)) {}
  double duration() const { return std::numbers::pi / omega; }
  double restitution() const { return std::exp(-gamma * duration()); }
};

}  // namespace pileflow::dem::testing
