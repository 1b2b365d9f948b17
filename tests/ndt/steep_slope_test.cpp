// A pile whose flanks start at or above mu, where the transport law diverges (SPEC §8,
// §10): the implicit monotone scheme must stay finite, non-negative and monotone in r,
// bring the slopes below mu, and keep the mass balance.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <tuple>

#include "core/ndt/solve.h"
#include "tests/ndt/ndt_test_support.h"

namespace pileflow::ndt {
namespace {

using analysis::Geometry;

class SteepSlope : public ::testing::TestWithParam<std::tuple<Geometry, double>> {};

TEST_P(SteepSlope, StaysStableNonNegativeAndMonotone) {
  const auto [geometry, slope_over_mu] = GetParam();
  Problem p = testing::reference_cone(geometry, slope_over_mu);
  p.duration_s = 0.5;
  const Solution s = solve(p);
  const double mu = p.law.mu;
  const double dr = p.disk_radius_mm / static_cast<double>(p.cells);
  const double top = s.cell_profiles.h_mm.front().front();
  const double round_off = 1e-12 * top;
  for (std::size_t k = 0; k < s.cell_profiles.h_mm.size(); ++k) {
    const auto& h = s.cell_profiles.h_mm[k];
    for (std::size_t i = 0; i < h.size(); ++i) {
      ASSERT_TRUE(std::isfinite(h[i])) << "frame " << k << " cell " << i;
      ASSERT_GE(h[i], -round_off) << "frame " << k << " cell " << i;
      ASSERT_LE(h[i], top + round_off) << "no cell rises above the initial apex";
      if (i + 1 < h.size()) {
        ASSERT_LE(h[i + 1], h[i] + round_off) << "frame " << k << " cell " << i;
      }
    }
    if (k > 0) {
      // Interior slopes are below mu after the first frame. The last half cell, where the
      // height drops to zero over the edge, is the steepest and the only one allowed to
      // sit at the capped law.
      double steepest = 0.0;
      for (std::size_t i = 0; i + 1 < h.size(); ++i) steepest = std::max(steepest, (h[i] - h[i + 1]) / dr);
      EXPECT_LT(steepest, mu) << "frame " << k;
    }
    EXPECT_NEAR(s.volume[k] + s.outflow_volume[k], s.volume.front(), 1e-13 * s.volume.front());
  }
}

TEST(SteepSlopeStep, OneStepOfASecondFromTwiceMuIsUnconditionallyStable) {
  // Backward Euler on a monotone flux: no step-length limit. A 2 mu cone, one 1 s step:
  // more than 10^4 times the explicit limit dr^2 / (2 h dv_bar/ds) on this mesh even where
  // s << mu, and far more near the cap.
  for (Geometry geometry : {Geometry::planar, Geometry::axisymmetric}) {
    const Problem p = testing::reference_cone(geometry, 2.0);
    const Mesh mesh(geometry, p.disk_radius_mm, p.cells);
    ImplicitStep stepper(mesh, p.law);
    std::vector<double> h = cell_averages(mesh, std::get<Cone>(p.initial));
    const double v0 = mesh.volume(h);
    const double top = h.front();
    const auto outcome = stepper.advance(h, 1.0);
    ASSERT_TRUE(outcome.has_value());
    for (std::size_t i = 0; i < h.size(); ++i) {
      EXPECT_GE(h[i], -1e-12 * top) << i;
      if (i + 1 < h.size()) {
        EXPECT_LE(h[i + 1], h[i] + 1e-12 * top) << i;
      }
    }
    EXPECT_NEAR(mesh.volume(h) + outcome->outflow_volume, v0, 1e-13 * v0);
  }
}

INSTANTIATE_TEST_SUITE_P(
    AtAndAboveMu, SteepSlope,
    ::testing::Combine(::testing::Values(Geometry::planar, Geometry::axisymmetric),
                       ::testing::Values(0.99, 0.999, 1.0, 1.2, 2.0)));

}  // namespace
}  // namespace pileflow::ndt
