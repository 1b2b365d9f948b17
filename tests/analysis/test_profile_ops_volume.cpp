// profile_volume against the closed-form volume of a triangle and a cone.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/analysis/profile_ops.h"

namespace pileflow::analysis {
namespace {

TEST(ProfileVolume, TriangleAndConeToMidpointAccuracy) {
  const double radius = 40.0, slope = 0.45, pitch = 0.05;
  ProfileGrid grid;
  grid.pitch_mm = pitch;
  grid.r0_mm = 0.5 * pitch;
  grid.size = static_cast<std::size_t>(radius / pitch);
  std::vector<double> h(grid.size);
  for (std::size_t i = 0; i < h.size(); ++i) h[i] = slope * (radius - grid.r(i));
  grid.geometry = Geometry::planar;
  // Both flanks of the triangle: R * (slope R).
  EXPECT_NEAR(profile_volume(grid, h), slope * radius * radius, 1e-9);
  grid.geometry = Geometry::axisymmetric;
  // Cone: pi R^2 H / 3; the midpoint rule errs by O(pitch^2).
  const double cone = std::numbers::pi * radius * radius * slope * radius / 3.0;
  EXPECT_NEAR(profile_volume(grid, h) / cone, 1.0, 1e-5);
  h[3] = std::nan("");  // an empty bin counts as zero height
  EXPECT_LT(profile_volume(grid, h), cone);
}

}  // namespace
}  // namespace pileflow::analysis
