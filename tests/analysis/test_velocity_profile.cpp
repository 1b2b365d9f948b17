// Velocity profiles of hand-built displacements (SPEC §7.5) and the exponential fit (§7.6).
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "core/analysis/velocity_profile.h"

namespace pileflow::analysis {
namespace {

constexpr double d = 0.5;
double law(double depth) { return 2.0 * std::exp(-depth / 1.5); }  // v_t0 = 2 mm/s, h_s = 1.5 mm

void add(GrainFrame& f, std::uint64_t id, double x, double y, double z) {
  f.id.push_back(id), f.x.push_back(x), f.y.push_back(y), f.z.push_back(z), f.d.push_back(d);
}

TEST(VelocityProfile, PlanarBothFlanksBinnedByDepthWithOutwardSign) {
  const ProfileGrid grid{Geometry::planar, 0.25, 0.5, 80};
  const std::vector<double> h(80, 10.0);  // flat surface at 10 mm
  GrainFrame a, b;
  a.t_s = 1.0, b.t_s = 1.5;
  std::uint64_t id = 0;
  for (int k = 0; k < 8; ++k) {
    const double depth = (k + 0.5) * d, v = law(depth);
    for (double x : {-10.1, -9.8, 9.9, 10.2}) {  // mean positions inside the 1 mm column, both flanks
      const double half = (x < 0 ? -1 : 1) * v * 0.5 / 2;  // outward displacement v dt over dt = 0.5 s
      add(a, id, x - half, 0, 10.0 - depth);
      add(b, id, x + half, 0, 10.0 - depth);
      ++id;
    }
  }
  add(a, 1000, 12.0, 0, 9.0);  // outside the column
  add(b, 1000, 13.0, 0, 9.0);
  add(a, 1001, 10.0, 0, 9.75);  // not in frame b (removed): ignored
  const VelocityProfile p = velocity_profile(a, b, h, grid, 10.0, 1.0, d);
  ASSERT_EQ(p.bins.size(), 8u);
  for (std::size_t k = 0; k < 8; ++k) {
    EXPECT_NEAR(p.bins[k].depth_mm, (k + 0.5) * d, 1e-12);
    EXPECT_EQ(p.bins[k].grains, 4u);
    // Expected: the law at the depth of the bin's grains; dx / dt with dx = v * 0.5 s.
    EXPECT_NEAR(p.bins[k].velocity_mm_s, law((k + 0.5) * d), 1e-9);
  }
}

TEST(VelocityProfile, AxisymmetricTakesTheRadialComponentInAnAnnulus) {
  const ProfileGrid grid{Geometry::axisymmetric, 0.25, 0.5, 80};
  const std::vector<double> h(80, 8.0);
  GrainFrame a, b;
  a.t_s = 0.0, b.t_s = 0.2;
  std::uint64_t id = 0;
  for (int k = 0; k < 6; ++k) {
    const double depth = (k + 0.5) * d, v = law(depth);
    for (int j = 0; j < 12; ++j) {
      const double angle = 2 * std::numbers::pi * j / 12.0;
      const double r = 20.0, ux = std::cos(angle), uy = std::sin(angle);
      // Radial v * dt about the mid position, plus a tangential drift that must not count.
      const double half = 0.5 * v * 0.2, tangential = 0.05;
      add(a, id, (r - half) * ux + tangential * uy, (r - half) * uy - tangential * ux, 8.0 - depth);
      add(b, id, (r + half) * ux - tangential * uy, (r + half) * uy + tangential * ux, 8.0 - depth);
      ++id;
    }
  }
  const VelocityProfile p = velocity_profile(a, b, h, grid, 20.0, 1.0, d);
  ASSERT_EQ(p.bins.size(), 6u);
  for (std::size_t k = 0; k < 6; ++k) {
    EXPECT_EQ(p.bins[k].grains, 12u);
    EXPECT_NEAR(p.bins[k].velocity_mm_s, law((k + 0.5) * d), 1e-9);
  }
}

VelocityProfile exponential_profile(double h, double v_t0, double h_s) {
  VelocityProfile p;
  p.h_mm = h;
  for (int k = 0; (k + 0.5) * d < h; ++k) {
    const double z = (k + 0.5) * d;
    p.bins.push_back({z, v_t0 * std::exp(-z / h_s), 0.0, 10});
  }
  return p;
}

TEST(ExponentialFit, RecoversANoiselessProfileAndRefusesThinPiles) {
  const SurfaceFlow flow = fit_exponential(exponential_profile(10.0, 2.0, 1.5), d);
  ASSERT_TRUE(flow.ok) << flow.note;
  EXPECT_NEAR(flow.v_t0_mm_s, 2.0, 1e-6);
  EXPECT_NEAR(flow.h_s_mm, 1.5, 1e-6);
  EXPECT_EQ(flow.points, 10u);  // bins 0.25 .. 4.75 mm lie above h/2 = 5 mm
  const SurfaceFlow thin = fit_exponential(exponential_profile(2.4, 2.0, 1.5), d);  // h < 5 d = 2.5
  EXPECT_FALSE(thin.ok);
  EXPECT_TRUE(std::isnan(thin.v_t0_mm_s));
}

TEST(ExponentialFit, StandardErrorsCoverTheTruthAsOftenAsTheyShould) {
  // 200 noisy profiles (sigma 0.05 mm/s per bin); one-sigma intervals should hold the
  // truth in about 68 % of them (binomial sd 3.3 %; the band allows 3 sd).
  int covered_v = 0, covered_h = 0;
  const int seeds = 200;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937_64 rng(static_cast<std::uint64_t>(seed));
    std::normal_distribution<double> noise(0.0, 0.05);
    VelocityProfile p = exponential_profile(12.0, 2.0, 1.5);
    for (auto& bin : p.bins) bin.velocity_mm_s += noise(rng);
    const SurfaceFlow flow = fit_exponential(p, d);
    ASSERT_TRUE(flow.ok);
    covered_v += std::abs(flow.v_t0_mm_s - 2.0) < flow.v_t0_err_mm_s;
    covered_h += std::abs(flow.h_s_mm - 1.5) < flow.h_s_err_mm;
  }
  EXPECT_NEAR(covered_v / double(seeds), 0.68, 0.10);
  EXPECT_NEAR(covered_h / double(seeds), 0.68, 0.10);
}

}  // namespace
}  // namespace pileflow::analysis
