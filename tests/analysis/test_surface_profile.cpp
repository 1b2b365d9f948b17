// Surface profiles of hand-built grain arrangements whose tops are known (SPEC §7.1).
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "core/analysis/surface_profile.h"

namespace pileflow::analysis {
namespace {

void add(GrainFrame& f, std::uint64_t id, double x, double y, double z, double d) {
  f.id.push_back(id);
  f.x.push_back(x);
  f.y.push_back(y);
  f.z.push_back(z);
  f.d.push_back(d);
}

TEST(SurfaceProfile, PlanarRawHeightIsTheHighestTopPerFlankAveragedOverFlanks) {
  GrainFrame f;
  add(f, 1, 0.20, 0, 1.00, 0.5);   // right flank bin 0: top 1.25
  add(f, 2, 0.30, 0, 0.50, 0.5);   // right flank bin 0: top 0.75 (lower, ignored)
  add(f, 3, -0.20, 0, 0.60, 0.5);  // left flank bin 0: top 0.85
  add(f, 4, 0.70, 0, -0.40, 0.5);  // top -0.15: below the floor, ignored
  const SurfaceProfile p = surface_profile(f, Geometry::planar, 0.5, 4, 0.5);
  // Hand value: mean of the two flank maxima (1.25 + 0.85) / 2.
  EXPECT_DOUBLE_EQ(p.raw_mm[0], 1.05);
  EXPECT_TRUE(std::isnan(p.raw_mm[1]));  // only a grain below the floor there
  EXPECT_TRUE(std::isnan(p.raw_mm[2]));
  EXPECT_DOUBLE_EQ(p.grid.r(0), 0.25);
  EXPECT_DOUBLE_EQ(p.grid.pitch_mm, 0.5);
}

TEST(SurfaceProfile, PlanarFlanksAreAveragedNotMaximised) {
  GrainFrame f;
  std::uint64_t id = 0;
  for (int i = 0; i < 10; ++i) {
    const double x = (i + 0.5) * 0.5;
    add(f, id++, x, 0, 2.0 - 0.25, 0.5);   // right tops 2.0
    add(f, id++, -x, 0, 1.0 - 0.25, 0.5);  // left tops 1.0
  }
  const SurfaceProfile p = surface_profile(f, Geometry::planar, 0.5, 10, 0.5);
  for (std::size_t i = 0; i < 10; ++i) {
    EXPECT_DOUBLE_EQ(p.raw_mm[i], 1.5);  // (2 + 1) / 2, not max = 2
    EXPECT_DOUBLE_EQ(p.h_mm[i], 1.5);
  }
}

TEST(SurfaceProfile, MovingAverageOfALinearProfileIsExactInsideAndClippedAtTheEnds) {
  GrainFrame f;
  for (int i = 0; i < 12; ++i) add(f, static_cast<std::uint64_t>(i), (i + 0.5) * 0.5, 0, 1.0 + 0.1 * i - 0.25, 0.5);
  const SurfaceProfile p = surface_profile(f, Geometry::planar, 0.5, 12, 0.5);
  for (std::size_t i = 2; i + 2 < 12; ++i) EXPECT_NEAR(p.h_mm[i], 1.0 + 0.1 * static_cast<double>(i), 1e-12);
  EXPECT_NEAR(p.h_mm[0], (1.0 + 1.1 + 1.2) / 3.0, 1e-12);  // window 0..2 at the grid's start
  EXPECT_NEAR(p.h_mm[1], (1.0 + 1.1 + 1.2 + 1.3) / 4.0, 1e-12);
}

TEST(SurfaceProfile, MovingAverageNeedsThreeFiniteValues) {
  const double n = std::nan("");
  const auto h = moving_average_5({1.0, n, n, n, 5.0, 6.0, 7.0});
  EXPECT_TRUE(std::isnan(h[2]));             // window 0..4 holds 1 and 5 only
  EXPECT_DOUBLE_EQ(h[5], (5.0 + 6.0 + 7.0) / 3.0);
}

TEST(SurfaceProfile, AxisymmetricRingIsTheMeanOfSectorMaxima) {
  // Ring 2 of 0.5 mm bins: r in [1, 1.5), centre 1.25 mm, 2 pi 1.25 / 0.5 = 15.7 -> 16 sectors.
  const int sectors = 16;
  const double r = 1.25;
  const auto at_sector = [&](int k) { return -std::numbers::pi + (k + 0.5) * 2.0 * std::numbers::pi / sectors; };
  GrainFrame f;
  add(f, 1, r * std::cos(at_sector(0)), r * std::sin(at_sector(0)), 1.0 - 0.25, 0.5);  // top 1
  add(f, 2, r * std::cos(at_sector(3)), r * std::sin(at_sector(3)), 2.0 - 0.25, 0.5);  // top 2
  add(f, 3, r * std::cos(at_sector(7)), r * std::sin(at_sector(7)), 3.0 - 0.25, 0.5);  // top 3
  add(f, 4, r * std::cos(at_sector(7)), r * std::sin(at_sector(7)), 0.5 - 0.25, 0.5);  // same sector, lower
  add(f, 5, r * std::cos(at_sector(12)), r * std::sin(at_sector(12)), 4.0 - 0.2, 0.4);  // top 4
  const SurfaceProfile p = surface_profile(f, Geometry::axisymmetric, 0.5, 4, 0.5);
  // Hand value: (1 + 2 + 3 + 4) / 4 over the four occupied sectors; a ring-wide max would be 4.
  EXPECT_DOUBLE_EQ(p.raw_mm[2], 2.5);
  EXPECT_TRUE(std::isnan(p.raw_mm[0]));
  EXPECT_TRUE(std::isnan(p.raw_mm[3]));
}

TEST(SurfaceProfile, AxisymmetricFullRingOfEqualColumnsGivesTheirHeight) {
  GrainFrame f;
  std::uint64_t id = 0;
  for (int ring = 0; ring < 8; ++ring) {
    const double r = (ring + 0.5) * 0.5;
    const int n = std::max(1, static_cast<int>(std::lround(2 * std::numbers::pi * r / 0.5)));
    for (int k = 0; k < n; ++k) {
      const double a = -std::numbers::pi + (k + 0.5) * 2 * std::numbers::pi / n;
      add(f, id++, r * std::cos(a), r * std::sin(a), 3.0 - 0.1 * ring - 0.25, 0.5);
    }
  }
  const SurfaceProfile p = surface_profile(f, Geometry::axisymmetric, 0.5, 8, 0.5);
  for (int ring = 0; ring < 8; ++ring) EXPECT_NEAR(p.raw_mm[static_cast<std::size_t>(ring)], 3.0 - 0.1 * ring, 1e-12);
  EXPECT_NEAR(p.h_mm[4], 3.0 - 0.4, 1e-12);  // linear in the ring index: the centred mean keeps it
}

}  // namespace
}  // namespace pileflow::analysis
