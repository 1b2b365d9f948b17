// Conservation and stability: an elastic frictionless dense gas in a box of fixed grains
// conserves energy (velocity Verlet is symplectic for the conservative spring, so the
// error stays bounded instead of drifting); a grain on a floor shaken with Gamma < 1 never
// leaves it; a shaken pile at Gamma = 10 and a stiff k_n = 1e6 stay bounded.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "core/dem/pile.h"
#include "core/dem/rng.h"
#include "tests/dem/helpers.h"

namespace pileflow::dem {
namespace {

// Fixed grains of diameter 1 spaced 0.6 apart on the faces of the cube (square in 2D)
// |x|, |y|, |z| <= half + 0.5: no free grain (d >= 0.7) can pass between them.
void build_box(World& w, double half) {
  const double edge = half + 0.5;
  const auto count = static_cast<int>(std::ceil(2 * edge / 0.6));
  const double step = 2 * edge / count;
  const bool planar = w.config().dimension == 2;
  for (int a = 0; a <= count; ++a) {
    const double u = -edge + a * step;
    if (planar) {
      for (const Vec3 x : {Vec3{u, 0, -edge}, Vec3{u, 0, edge}, Vec3{-edge, 0, u}, Vec3{edge, 0, u}}) {
        w.add_grain(x, {}, {}, 1.0, GrainKind::floor);
      }
      continue;
    }
    for (int b = 0; b <= count; ++b) {
      const double v = -edge + b * step;
      for (const Vec3 x : {Vec3{u, v, -edge}, Vec3{u, v, edge}, Vec3{u, -edge, v}, Vec3{u, edge, v},
                           Vec3{-edge, u, v}, Vec3{edge, u, v}}) {
        w.add_grain(x, {}, {}, 1.0, GrainKind::floor);
      }
    }
  }
}

// Floor plus a pile filled at phi_init (SPEC §6) of the given flank slope.
World small_pile(const WorldConfig& cfg, double radius, double slope, std::uint64_t seed) {
  World w(cfg);
  build_floor(w, radius);
  Rng rng(seed);
  FillSpec fill;
  fill.radius = radius;
  fill.slope = slope;
  fill.packing_fraction = cfg.dimension == 2 ? 0.75 : 0.55;
  fill_pile(w, fill, rng);
  return w;
}

class Conservation : public ::testing::TestWithParam<int> {};

TEST_P(Conservation, ElasticFrictionlessGasEnergyBounded) {
  const int dim = GetParam();
  // Five gases (seeds): the error at the end of one run is one sample of a fluctuating
  // quantity (rounding alone moves it; over seeds 1-12 one run in twelve ended above
  // 1e-3), so the bound on it is asserted for the median run, the bound on the worst
  // error for every run.
  std::vector<double> final_errors;
  for (std::uint64_t seed = 7; seed < 12; ++seed) {
    WorldConfig cfg = testing::config(dim, 1e4, 2.0 / 7.0, 0.0, 1.0, 50.0);
    World w(cfg);
    const double half = dim == 2 ? 7.0 : 3.5;
    build_box(w, half);
    Rng rng(seed);
    // Grains on a lattice (no initial overlap) with random velocities: packing ~0.4-0.5.
    for (double x = -half + 0.5; x <= half - 0.5; x += 1.05) {
      for (double y = dim == 2 ? 0.0 : -half + 0.5; y <= (dim == 2 ? 0.0 : half - 0.5); y += 1.05) {
        for (double z = -half + 0.5; z <= half - 0.5; z += 1.05) {
          const Vec3 v{rng.uniform(-1, 1), dim == 2 ? 0.0 : rng.uniform(-1, 1), rng.uniform(-1, 1)};
          w.add_grain({x, y, z}, v, {}, rng.uniform(0.7071, 1.0), GrainKind::free);
        }
      }
    }
    w.prepare();
    const double e0 = w.energies().total();
    double worst = 0.0;
    for (int k = 0; k < 100000; ++k) {
      w.step();
      if (k % 100 == 0) worst = std::max(worst, std::fabs(w.energies().total() - e0) / e0);
    }
    final_errors.push_back(std::fabs(w.energies().total() - e0) / e0);
    RecordProperty("max_relative_energy_error_seed_" + std::to_string(seed), std::to_string(worst));
    // Bounded: at dt = t_col/50 the energy error of a contact is O((dt/t_col)^2) ~ 1e-3
    // while it lasts and vanishes once the grains separate; no secular drift.
    EXPECT_LT(worst, 5e-3) << "seed " << seed;
    EXPECT_GT(w.neighbour_rebuilds(), 10U);
  }
  std::nth_element(final_errors.begin(), final_errors.begin() + 2, final_errors.end());
  EXPECT_LT(final_errors[2], 1e-3);
}

TEST_P(Conservation, GrainOnFloorBelowOneGNeverLeavesIt) {
  const int dim = GetParam();
  WorldConfig cfg = testing::config(dim, 1e4, 2.0 / 7.0, 0.8, 0.8, 20.0, 1.0);
  // Gamma = A omega^2 / g = 0.5 at the reference frequency (200 Hz = 1.43 core units).
  const double omega = 2 * std::numbers::pi * 1.43;
  cfg.floor.amplitude = 0.5 / (omega * omega);
  cfg.floor.angular_frequency = omega;
  cfg.floor.ramp_duration = 1.0;
  cfg.skin = 0.3 + cfg.floor.max_excursion();
  World w(cfg);
  build_floor(w, 3.0);
  const auto grain = w.add_grain({0.0, 0.0, 0.5 - 1e-4}, {}, {}, 1.0, GrainKind::free);
  w.advance_to(2.0);  // ramp over and settled on the floor
  for (int k = 0; k < 20000; ++k) {
    w.step();
    ASSERT_GT(w.energies().contacts, 0U) << "grain lost contact at t = " << w.time();
  }
  EXPECT_LT(std::fabs(testing::position(w, grain).x), 0.05);
}

struct Shaken {
  double k_n, gamma, duration;
};

class ShakenPile : public ::testing::TestWithParam<std::tuple<int, Shaken>> {};

TEST_P(ShakenPile, StaysBoundedWithoutTunnelling) {
  const int dim = std::get<0>(GetParam());
  const Shaken shaken = std::get<1>(GetParam());
  WorldConfig cfg = testing::config(dim, shaken.k_n, 2.0 / 7.0, 0.8, 0.8, 20.0, 1.0);
  const double omega = 2 * std::numbers::pi * 1.43;
  cfg.floor.amplitude = shaken.gamma / (omega * omega);
  cfg.floor.angular_frequency = omega;
  cfg.floor.ramp_duration = 0.5;
  cfg.skin = 0.3 + cfg.floor.max_excursion();
  const double radius = dim == 2 ? 15.0 : 6.0;
  cfg.removal_radius = radius;
  World w = small_pile(cfg, radius, 0.6, 3);
  double worst_overlap = 0.0;
  while (w.time() < shaken.duration) {
    w.step();
    const auto& g = w.grains();
    const auto& c = w.contacts();
    for (std::size_t p = 0; p < c.size(); ++p) {
      const double ov = 0.5 * (g.diameter[c.first[p]] + g.diameter[c.second[p]]) -
                        norm(g.position[c.first[p]] - g.position[c.second[p]]);
      worst_overlap = std::max(worst_overlap, ov);
    }
    // No grain tunnels through the floor: centres over the disk stay above its top.
    for (std::size_t i = 0; i < g.size(); ++i) {
      if (g.kind[i] != GrainKind::free) continue;
      const double r = dim == 2 ? std::fabs(g.position[i].x) : std::hypot(g.position[i].x, g.position[i].y);
      if (r < radius - 1.0) {
        ASSERT_GT(g.position[i].z, -cfg.floor.amplitude) << "grain " << g.id[i] << " below the floor";
      }
    }
  }
  // Impacts at the floor's peak speed v = A omega (1.1 sqrt(g d) at Gamma = 10) compress
  // by about v sqrt(m/k_n) (0.011 d at k_n = 1e4); allow a few times that.
  const double v_peak = cfg.floor.amplitude * omega;
  EXPECT_LT(worst_overlap, 5.0 * std::max(v_peak, 1.0) / std::sqrt(shaken.k_n));
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ShakenPile,
    ::testing::Combine(::testing::Values(2, 3),
                       ::testing::Values(Shaken{1e4, 10.0, 20.0}, Shaken{1e6, 6.0, 3.0})),
    [](const auto& info) {
      const Shaken s = std::get<1>(info.param);
      return std::to_string(std::get<0>(info.param)) + "D_kn" + std::to_string(static_cast<int>(std::log10(s.k_n))) +
             "_Gamma" + std::to_string(static_cast<int>(s.gamma));
    });

TEST_P(Conservation, SettledPileStaysPut) {
  const int dim = GetParam();
  WorldConfig cfg = testing::config(dim, 1e4, 2.0 / 7.0, 0.8, 0.8, 20.0, 1.0);
  const double radius = dim == 2 ? 15.0 : 6.0;
  cfg.removal_radius = radius;
  World w = small_pile(cfg, radius, 0.4, 5);
  w.advance_to(60.0);
  ASSERT_LT(w.kinetic_energy_per_free_grain(), 1e-5);
  const auto before = w.grains();
  w.advance_to(90.0);
  double worst = 0.0;
  for (std::size_t i = 0; i < before.size(); ++i) {
    worst = std::max(worst, norm(testing::position(w, before.id[i]) - before.position[i]));
  }
  EXPECT_LT(worst, 0.01);
}

INSTANTIATE_TEST_SUITE_P(Dimensions, Conservation, ::testing::Values(2, 3),
                         [](const auto& info) { return std::to_string(info.param) + "D"; });

}  // namespace
}  // namespace pileflow::dem
