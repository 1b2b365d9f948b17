// Pattern matching (SPEC §7.7) on synthetic rough profiles with a known motion.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "core/analysis/pattern_match.h"
#include "tests/analysis/synthetic_surface.h"

namespace pileflow::analysis {
namespace {

using testing::Texture;

constexpr double pitch = 0.05;  // the laser's 50 um pixels
constexpr double frame_s = 0.02;

// Frames at 50 Hz of base(r) + texture moved outward at velocity (mm/s).
template <class Base>
ProfileSeries moving_series(const Texture& texture, Base base, double velocity, std::size_t frames) {
  ProfileSeries s;
  s.grid = ProfileGrid{Geometry::axisymmetric, 0.0, pitch, 800};
  for (std::size_t f = 0; f < frames; ++f) {
    const double t = static_cast<double>(f) * frame_s;
    std::vector<double> h(800);
    for (std::size_t i = 0; i < 800; ++i) h[i] = base(s.grid.r(i)) + texture.at(s.grid.r(i), velocity * t);
    s.t_s.push_back(t);
    s.h_mm.push_back(std::move(h));
  }
  return s;
}

double cone(double r) { return 18.0 - 0.4 * r; }

TEST(PatternMatch, RecoversAKnownShiftToATenthOfAPixel) {
  // 1.37 mm/s: 0.0274 mm = 0.548 px per frame, so the shifts are fractional pixels.
  const double velocity = 1.37;
  for (Detrend detrend : {Detrend::linear, Detrend::quadratic}) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
      const Texture texture(seed, -5.0, 45.0);
      const ProfileSeries s = moving_series(texture, cone, velocity, 30);
      PatternOptions options;
      options.detrend = detrend;
      options.dt0_s = 0.08;
      const PatternMatch m = match_surface(s, 0, 15.0, options);
      ASSERT_EQ(m.intervals.size(), 6u);
      EXPECT_EQ(m.window, WindowStatus::full);
      for (const auto& i : m.intervals) {
        EXPECT_TRUE(i.kept);
        // Expected shift: velocity * Dt by construction; a tenth of a pixel allowed.
        EXPECT_NEAR(i.shift_mm, velocity * i.dt_s, 0.1 * pitch) << to_string(detrend) << " Dt " << i.dt_s;
      }
      EXPECT_NEAR(m.velocity_mm_s, velocity, 0.1 * pitch / 0.1);
    }
  }
}

// Frames whose textures are independent. How often a chance peak passes 0.4 depends on
// how many independent features the window holds: with pixel-scale roughness (sigma 1 px,
// 20 bumps per mm) f_cc of unrelated frames scatters by about 0.1 and the threshold rejects
// them; with grain-scale texture (sigma 3 px, 4 per mm, about 20 features in 10 mm) chance
// peaks pass often. Both rates are printed; docs/analysis.md quotes them.
TEST(PatternMatch, ThresholdRejectsUncorrelatedFrames) {
  const auto false_matches = [](double width_mm, double per_mm, std::size_t& velocities) {
    std::size_t kept = 0, intervals = 0;
    velocities = 0;
    for (std::uint64_t seed = 0; seed < 40; ++seed) {
      ProfileSeries s;
      s.grid = ProfileGrid{Geometry::axisymmetric, 0.0, pitch, 800};
      for (std::size_t f = 0; f < 12; ++f) {
        Texture texture(1000 * seed + f, -5.0, 45.0, per_mm);
        texture.width_mm = width_mm;
        std::vector<double> h(800);
        for (std::size_t i = 0; i < 800; ++i) h[i] = cone(s.grid.r(i)) + texture.at(s.grid.r(i), 0.0);
        s.t_s.push_back(static_cast<double>(f) * frame_s);
        s.h_mm.push_back(std::move(h));
      }
      PatternOptions options;
      options.dt0_s = 0.04;
      const PatternMatch m = match_surface(s, 0, 25.0, options);
      for (const auto& i : m.intervals) kept += i.kept, ++intervals;
      velocities += std::isfinite(m.velocity_mm_s);
    }
    EXPECT_EQ(intervals, 240u);
    return static_cast<double>(kept) / static_cast<double>(intervals);
  };
  std::size_t fine_velocities = 0, coarse_velocities = 0;
  const double fine = false_matches(0.05, 20.0, fine_velocities);
  const double coarse = false_matches(0.15, 4.0, coarse_velocities);
  std::printf("[ measured ] unrelated frames passing f_cc > 0.4: pixel-scale texture %.3f (%zu of 40 velocities), "
              "grain-scale texture %.3f (%zu of 40)\n", fine, fine_velocities, coarse, coarse_velocities);
  // Not a hard guarantee: chance peaks over 81 searched shifts do pass now and then (1.7 %
  // of intervals when measured); "rare" is taken as under 5 %, and the rate must grow with
  // the feature size as argued above.
  EXPECT_LT(fine, 0.05);
  EXPECT_LT(fine_velocities, 8u);
  EXPECT_GT(coarse, fine);
}

TEST(PatternMatch, WindowShrinksNearTheEdgeAndIsRefusedWhenNoRoomIsLeft) {
  const Texture texture(7, -5.0, 45.0);
  const ProfileSeries s = moving_series(texture, cone, 1.0, 20);
  PatternOptions options;  // half window 5, max shift 2: r = 35 has 39.95 - 35 - 2 = 2.95 mm of room
  const PatternMatch edge = match_surface(s, 0, 35.0, options);
  EXPECT_EQ(edge.window, WindowStatus::shrunk);
  EXPECT_NEAR(edge.half_window_mm, 2.95, 1e-9);
  EXPECT_NEAR(edge.velocity_mm_s, 1.0, 0.05);
  const PatternMatch refused = match_surface(s, 0, 39.0, options);
  EXPECT_EQ(refused.window, WindowStatus::refused);
  EXPECT_TRUE(std::isnan(refused.velocity_mm_s));
}

TEST(PatternMatch, StudyDt0FollowsTheTableOfTheStudy) {
  // SPEC §7.7: 0.12, 0.08, 0.04, 0.00 s at r = 5, 15, 25, 35 mm.
  EXPECT_NEAR(study_dt0_s(5), 0.12, 1e-12);
  EXPECT_NEAR(study_dt0_s(15), 0.08, 1e-12);
  EXPECT_NEAR(study_dt0_s(25), 0.04, 1e-12);
  EXPECT_NEAR(study_dt0_s(35), 0.00, 1e-12);
}

// The bias of the study's linear detrend on a curved profile, against the quadratic one.
// Base: a cone with a rounded top, h = 20 - 0.4 sqrt(r² + r_c²) (r_c = 5 mm, curvature
// -0.4 r_c² / (r² + r_c²)^{3/2}); texture moving outward at 1.0 mm/s. The numbers printed
// here are the measurement quoted in docs/analysis.md.
TEST(PatternMatch, QuadraticDetrendRemovesTheCurvatureBiasOfTheLinearOne) {
  const double velocity = 1.0;
  const auto rounded = [](double r) { return 20.0 - 0.4 * std::sqrt(r * r + 25.0); };
  for (double r : {5.0, 15.0, 25.0}) {
    std::vector<double> bias[2];
    int failed[2] = {0, 0};
    const int seeds = 40;
    for (int seed = 0; seed < seeds; ++seed) {
      const Texture texture(100 + static_cast<std::uint64_t>(seed), -5.0, 45.0);
      const ProfileSeries s = moving_series(texture, rounded, velocity, 20);
      for (int k = 0; k < 2; ++k) {
        PatternOptions options;
        options.detrend = k == 0 ? Detrend::linear : Detrend::quadratic;
        options.dt0_s = study_dt0_s(r);
        const double v = match_surface(s, 0, r, options).velocity_mm_s;
        if (std::isfinite(v)) bias[k].push_back((v - velocity) / velocity);
        else ++failed[k];
      }
    }
    double mean[2], se[2];
    for (int k = 0; k < 2; ++k) {
      const double n = static_cast<double>(bias[k].size());
      double sum = 0, squares = 0;
      for (double b : bias[k]) sum += b;
      mean[k] = sum / n;
      for (double b : bias[k]) squares += (b - mean[k]) * (b - mean[k]);
      se[k] = std::sqrt(squares / (n - 1) / n);
    }
    std::printf("[ measured ] r = %4.1f mm: linear bias %+.4f +- %.4f (%d of %d without a match), "
                "quadratic %+.4f +- %.4f (%d without)\n",
                r, mean[0], se[0], failed[0], seeds, mean[1], se[1], failed[1]);
    EXPECT_EQ(failed[1], 0) << "r = " << r;
    EXPECT_LT(std::abs(mean[1]), 3 * se[1] + 0.01) << "r = " << r;
    // The curvature is strongest at r = 5 mm: there the linear detrend loses matches or is biased.
    if (r == 5.0) {
      EXPECT_TRUE(failed[0] > 0 || std::abs(mean[0]) - std::abs(mean[1]) > 2 * std::hypot(se[0], se[1]));
    }
  }
}

}  // namespace
}  // namespace pileflow::analysis
