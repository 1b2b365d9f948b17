// Binary normal impacts against the closed form of the linear spring-dashpot (SPEC §3).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "tests/dem/helpers.h"

namespace pileflow::dem {
namespace {

using testing::Oscillator;

struct Impact {
  double restitution;
  double duration;
};

// Grain A (diameter da) moves at +1 towards grain B (diameter db, free or fixed) along
// the collision axis, no gravity; measures e and the contact time from the trajectory.
// `phase` in [0, 1) shifts the start by that fraction of a step, so the first touch falls
// at a different point between two steps.
Impact collide(int dim, double e, double da, double db, bool b_fixed, double dt_fraction, double phase = 0.0) {
  WorldConfig cfg = testing::config(dim, 1e4, 2.0 / 7.0, 0.8, e, dt_fraction);
  World w(cfg);
  const double gap = 0.5 * (da + db) + 0.02 + phase * cfg.dt;
  const auto a = w.add_grain({-gap, 0, 0}, {1.0, 0, 0}, {}, da, GrainKind::free);
  const auto b = w.add_grain({0, 0, 0}, {}, {}, db, b_fixed ? GrainKind::floor : GrainKind::free);
  double touching = 0.0;
  const double v_before = 1.0;
  for (int k = 0; k < 200000; ++k) {
    w.step();
    const double dist = testing::position(w, a).x - testing::position(w, b).x;
    if (-dist <= 0.5 * (da + db)) touching += cfg.dt;
    if (touching > 0 && -dist > 0.5 * (da + db) + 0.01) break;
  }
  const double v_rel = testing::velocity(w, a).x - testing::velocity(w, b).x;
  return {-v_rel / v_before, touching};
}

double reduced_mass(int dim, double da, double db, bool b_fixed) {
  const double ma = std::pow(da, dim), mb = std::pow(db, dim);
  return b_fixed ? ma : ma * mb / (ma + mb);
}

class NormalImpact : public ::testing::TestWithParam<int> {};

TEST_P(NormalImpact, RestitutionAndDurationMatchClosedForm) {
  const int dim = GetParam();
  const LinearLaw law = testing::linear_law(1e4, 2.0 / 7.0, 0.8, 0.8);
  // SPEC §3 quotes eta_n ≈ 10.02 and t_col ≈ 0.0223 for k_n = 1e4, e = 0.8.
  EXPECT_NEAR(law.normal_damping, 10.02, 0.01);
  EXPECT_NEAR(law.collision_time, 0.0223, 0.0001);
  struct Case { double da, db; bool fixed; };
  const std::vector<Case> cases = {{1.0, 1.0, false}, {1.0, 0.75, false}, {0.8, 1.0, true}};
  for (double e : {0.7, 0.8, 0.9, 1.0}) {
    const double eta = testing::linear_law(1e4, 2.0 / 7.0, 0.8, e).normal_damping;
    for (const Case& c : cases) {
      const Oscillator exact(1e4, eta, reduced_mass(dim, c.da, c.db, c.fixed));
      const Impact got = collide(dim, e, c.da, c.db, c.fixed, 100.0);
      SCOPED_TRACE(::testing::Message() << "e=" << e << " da=" << c.da << " db=" << c.db << " fixed=" << c.fixed);
      EXPECT_NEAR(got.restitution, exact.restitution(), 0.01);
      const double dt = testing::linear_law(1e4, 2.0 / 7.0, 0.8, e).collision_time / 100.0;
      EXPECT_NEAR(got.duration, exact.duration(), 2.0 * dt);
    }
    // Equal largest grains: the closed form is SPEC §3's own e.
    const Oscillator pair(1e4, eta, 0.5);
    EXPECT_NEAR(pair.restitution(), e, 1e-12);
  }
}

TEST_P(NormalImpact, ErrorShrinksWithTimeStep) {
  const int dim = GetParam();
  const double eta = testing::linear_law(1e4, 2.0 / 7.0, 0.8, 0.8).normal_damping;
  const Oscillator exact(1e4, eta, 0.5);
  // The error depends on where between two steps the contact begins: average |error|
  // over 16 phases of the first touch.
  std::vector<double> errors;
  for (double fraction : {10.0, 20.0, 40.0, 80.0, 160.0}) {
    double mean = 0.0;
    for (int k = 0; k < 16; ++k) {
      mean += std::fabs(collide(dim, 0.8, 1.0, 1.0, false, fraction, (k + 0.5) / 16).restitution -
                        exact.restitution()) / 16;
    }
    errors.push_back(mean);
  }
  // Observed: first order in dt (contact begins and ends between steps), each halving of
  // dt halves the error (1.1e-2, 4.7e-3, 2.3e-3, 1.1e-3, 5.6e-4 in 3D).
  for (std::size_t k = 1; k < errors.size(); ++k) {
    EXPECT_LT(errors[k], errors[k - 1]) << "refinement " << k;
  }
  const double order = std::log2(errors[1] / errors.back()) / 3.0;
  RecordProperty("observed_order", std::to_string(order));
  EXPECT_GT(order, 0.8);
  EXPECT_LT(order, 1.3);
  EXPECT_LT(errors[1], 0.02);  // the default dt = t_col/20
}

TEST_P(NormalImpact, StiffContactWithItsOwnStep) {
  const int dim = GetParam();
  WorldConfig cfg = testing::config(dim, 1e6, 2.0 / 7.0, 0.8, 0.8, 20.0);
  World w(cfg);
  const auto a = w.add_grain({-1.01, 0, 0}, {1.0, 0, 0}, {}, 1.0, GrainKind::free);
  const auto b = w.add_grain({0, 0, 0}, {}, {}, 1.0, GrainKind::free);
  w.advance_to(0.2);
  const double v_rel = testing::velocity(w, a).x - testing::velocity(w, b).x;
  EXPECT_NEAR(-v_rel, 0.8, 0.02);
}

INSTANTIATE_TEST_SUITE_P(Dimensions, NormalImpact, ::testing::Values(2, 3),
                         [](const auto& info) { return std::to_string(info.param) + "D"; });

}  // namespace
}  // namespace pileflow::dem
