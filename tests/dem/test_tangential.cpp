// Oblique impacts and slide-to-roll on a flat surface (a fixed grain of diameter 1e4),
// against closed forms of the contact law of SPEC §3.
#include <gtest/gtest.h>

#include <cmath>

#include "tests/dem/helpers.h"

namespace pileflow::dem {
namespace {

constexpr double kFlat = 1e4;  // diameter of the fixed grain that serves as a flat surface

struct Probe {
  World world;
  std::uint64_t grain;
};

// A grain of diameter 1 at height z above a flat surface whose top is z = 0.
Probe on_flat(const WorldConfig& cfg, double z, const Vec3& v) {
  Probe p{World(cfg), 0};
  p.world.add_grain({0, 0, -0.5 * kFlat}, {}, {}, kFlat, GrainKind::floor);
  p.grain = p.world.add_grain({0, 0, z}, v, {}, 1.0, GrainKind::free);
  return p;
}

// m r^2 / I for a grain of diameter 1: disk 2, sphere 5/2 (SPEC §2 inertia).
double mr2_over_i(int dim) { return dim == 2 ? 2.0 : 2.5; }

class Tangential : public ::testing::TestWithParam<int> {};

TEST_P(Tangential, GrossSlidingImpulseIsMuTimesNormalImpulse) {
  const int dim = GetParam();
  const double mu = 0.3, e = 0.8, v_n = 1.0, v_t = 5.0;
  const WorldConfig cfg = testing::config(dim, 1e4, 2.0 / 7.0, mu, e, 400.0);
  Probe p = on_flat(cfg, 0.51, {v_t, 0, -v_n});
  p.world.advance_to(0.1);
  // Closed form: sliding throughout, the tangential impulse is mu * integral |F_n| dt with
  // F_n = -m delta'' of the damped oscillator (m_eff = m = 1 on a fixed surface). delta''
  // changes sign once, at omega t* = atan2(2 gamma omega, gamma^2 - omega^2).
  const testing::Oscillator osc(1e4, std::get<LinearLaw>(cfg.law).normal_damping, 1.0);
  const double w = osc.omega, g = osc.gamma;
  auto rate = [&](double t) { return (v_n / w) * std::exp(-g * t) * (w * std::cos(w * t) - g * std::sin(w * t)); };
  const double t_star = std::atan2(2 * g * w, g * g - w * w) / w;
  const double normal_abs_impulse =
      std::fabs(rate(t_star) - rate(0)) + std::fabs(rate(osc.duration()) - rate(t_star));
  const double impulse = mu * normal_abs_impulse;
  const Vec3 v = testing::velocity(p.world, p.grain);
  const Vec3 spin = testing::spin(p.world, p.grain);
  const double inertia = 1.0 / mr2_over_i(dim) * 0.25;  // I = m r^2 / (m r^2 / I)
  EXPECT_NEAR(v.x, v_t - impulse, 0.01 * impulse);
  EXPECT_NEAR(spin.y, 0.5 * impulse / inertia, 0.01 * 0.5 * impulse / inertia);
  EXPECT_NEAR(v.z, osc.restitution() * v_n, 0.01);  // m_eff = m on a fixed surface
}

TEST_P(Tangential, StickingImpactReversesContactPointVelocity) {
  const int dim = GetParam();
  // With k_t/k_n = 1/(1 + m r^2/I) (2/7 for spheres, 1/3 for disks) the tangential and
  // normal oscillations of an elastic impact share their period, so a contact that sticks
  // throughout ends with the contact-point velocity reversed (tangential restitution -1).
  const double ratio = 1.0 / (1.0 + mr2_over_i(dim));
  const double v_n = 1.0, v_c0 = 0.5;
  const WorldConfig cfg = testing::config(dim, 1e4, ratio, 0.8, 1.0, 400.0);
  Probe p = on_flat(cfg, 0.505, {v_c0, 0, -v_n});
  p.world.advance_to(0.1);
  const Vec3 v = testing::velocity(p.world, p.grain);
  const Vec3 spin = testing::spin(p.world, p.grain);
  const double v_c = v.x - 0.5 * spin.y;  // contact point at the bottom
  EXPECT_NEAR(v_c / v_c0, -1.0, 0.02);
  EXPECT_NEAR(v.x, v_c0 - 2.0 * v_c0 * ratio, 0.02 * v_c0);
  EXPECT_NEAR(v.z, v_n, 0.01);
}

TEST_P(Tangential, SlidingGrainEndsRollingAtClassicalFraction) {
  const int dim = GetParam();
  const WorldConfig cfg = testing::config(dim, 1e4, 2.0 / 7.0, 0.5, 0.8, 20.0, 1.0);
  // Start at the static overlap m g / k_n so the grain does not bounce.
  Probe p = on_flat(cfg, 0.5 - 1.0 / 1e4, {1.0, 0, 0});
  p.world.advance_to(3.0);
  // The tangential spring keeps oscillating after sticking (no tangential damping): average.
  double mean = 0.0;
  int samples = 0;
  while (p.world.time() < 4.0) {
    p.world.step();
    mean += testing::velocity(p.world, p.grain).x;
    ++samples;
  }
  mean /= samples;
  // v_final = v0 (m r^2/I) / (1 + m r^2/I): 5/7 for a sphere, 2/3 for a disk.
  const double expected = dim == 2 ? 2.0 / 3.0 : 5.0 / 7.0;
  EXPECT_NEAR(mean, expected, 0.01);
}

INSTANTIATE_TEST_SUITE_P(Dimensions, Tangential, ::testing::Values(2, 3),
                         [](const auto& info) { return std::to_string(info.param) + "D"; });

}  // namespace
}  // namespace pileflow::dem
