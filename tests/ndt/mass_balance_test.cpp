// Exact mass balance (SPEC §10, §6 last paragraph): the volume on the disk changes only by
// what flows over the edge, to round-off, in both geometries.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/ndt/solve.h"
#include "tests/ndt/ndt_test_support.h"

namespace pileflow::ndt {
namespace {

using analysis::Geometry;

class MassBalance : public ::testing::TestWithParam<Geometry> {};

TEST_P(MassBalance, VolumeChangeEqualsMinusOutflowToRoundOff) {
  Problem p = testing::reference_cone(GetParam(), 0.9);
  const Solution s = solve(p);
  const double v0 = s.volume.front();
  ASSERT_GT(v0, 0.0);
  for (std::size_t k = 0; k < s.volume.size(); ++k) {
    EXPECT_NEAR(s.volume[k] + s.outflow_volume[k], v0, 1e-13 * v0) << "frame " << k;
  }
  // The balance is not trivially met: a good part of the pile has left.
  EXPECT_GT(s.outflow_volume.back(), 0.05 * v0);
  for (std::size_t k = 1; k < s.outflow_volume.size(); ++k) {
    EXPECT_GE(s.outflow_volume[k], s.outflow_volume[k - 1]) << "outflow never flows back";
  }
}

TEST_P(MassBalance, InitialVolumeIsTheConesVolume) {
  // Triangle (both flanks): slope R^2; cone: pi slope R^3 / 3.
  Problem p = testing::reference_cone(GetParam(), 0.5);
  p.duration_s = 0.0;
  const Solution s = solve(p);
  const double slope = std::get<Cone>(p.initial).slope;
  const double r = p.disk_radius_mm;
  const double exact = GetParam() == Geometry::planar ? slope * r * r : std::numbers::pi * slope * r * r * r / 3.0;
  EXPECT_NEAR(s.volume.front(), exact, 1e-13 * exact);
}

INSTANTIATE_TEST_SUITE_P(BothGeometries, MassBalance,
                         ::testing::Values(Geometry::planar, Geometry::axisymmetric));

}  // namespace
}  // namespace pileflow::ndt
