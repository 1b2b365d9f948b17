// Slope and flux of analytic, mass-conserving profiles h(r, t) (SPEC §7.2–§7.4).
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "core/analysis/flux.h"
#include "core/analysis/slope.h"

namespace pileflow::analysis {
namespace {

template <class F>
std::vector<double> sample(const ProfileGrid& g, F f) {
  std::vector<double> h(g.size);
  for (std::size_t i = 0; i < g.size; ++i) h[i] = f(g.r(i));
  return h;
}

const ProfileGrid lab_grid{Geometry::planar, 0.0, 0.05, 800};  // laser: pixel i at i * 50 um
const ProfileGrid sim_grid{Geometry::planar, 0.25, 0.5, 80};   // 1 d bins, centres (i + 1/2) d

TEST(Slope, LeastSquaresLineOfAParabolaOverASymmetricWindowHasTheParabolasDerivative) {
  // h = 10 - 0.3 r + 0.002 r²; on a symmetric window the even part does not tilt the line,
  // so the fitted gradient is h'(r) = -0.3 + 0.004 r exactly.
  const auto h = sample(lab_grid, [](double r) { return 10 - 0.3 * r + 0.002 * r * r; });
  const SlopeAt s = slope_at(lab_grid, h, 20.0, 5.0);
  EXPECT_NEAR(s.gradient, -0.22, 1e-10);
  EXPECT_NEAR(s.slope, 0.22, 1e-10);
  EXPECT_FALSE(s.clipped);
  EXPECT_EQ(s.points, 201u);
}

TEST(Slope, SineProfileMatchesTheContinuousLeastSquaresSlope) {
  // Continuous LS slope of sin(k r) over [r - w, r + w]:
  // k cos(k r) * 3 (sin(kw) - kw cos(kw)) / (kw)³ (moment integral of u sin(k u)).
  // The discrete sums over the 2n + 1 points |u| <= w are midpoint sums over
  // |u| <= w + pitch/2, so that is the continuous window to compare with (O(pitch²)).
  const double k = 0.2, w = 5.0, r = 17.0;
  const auto h = sample(lab_grid, [k](double x) { return 3.0 * std::sin(k * x); });
  const double kw = k * (w + 0.5 * lab_grid.pitch_mm);
  const double expected = 3.0 * k * std::cos(k * r) * 3.0 * (std::sin(kw) - kw * std::cos(kw)) / (kw * kw * kw);
  const SlopeAt s = slope_at(lab_grid, h, r, w);
  EXPECT_NEAR(s.gradient, expected, 1e-3 * std::abs(expected));  // O(pitch²) from the discrete sums
}

TEST(Slope, WindowIsClippedAtTheGridEndAndRefusedWhenTooShort) {
  const auto h = sample(lab_grid, [](double r) { return 20 - 0.4 * r; });
  const SlopeAt edge = slope_at(lab_grid, h, 37.0, 5.0);  // window to 42 mm, grid ends at 39.95
  EXPECT_TRUE(edge.clipped);
  EXPECT_NEAR(edge.slope, 0.4, 1e-10);
  const SlopeAt beyond = slope_at(lab_grid, h, 41.0, 5.0);  // 80 of 201 points left
  EXPECT_TRUE(beyond.clipped);
  EXPECT_TRUE(std::isnan(beyond.slope));
}

TEST(Slope, DropoutsAreSkipped) {
  auto h = sample(lab_grid, [](double r) { return 20 - 0.4 * r; });
  for (std::size_t i = 300; i < 500; i += 3) h[i] = std::nan("");
  EXPECT_NEAR(slope_at(lab_grid, h, 20.0, 5.0).slope, 0.4, 1e-10);
}

// Planar: h = H0 exp(-lambda t) cos(pi x / 2L) + B conserves mass with the flux
// q(x, t) = lambda H0 exp(-lambda t) (2L/pi) sin(pi x / 2L); over [t, t + dt] the mean flux is
// exactly H0 (exp(-lambda t) - exp(-lambda (t + dt))) / dt * (2L/pi) sin(pi x / 2L).
TEST(Flux, PlanarCosineDecayGivesTheAnalyticMeanFlux) {
  const double H0 = 8.0, B = 2.0, L = 40.0, lambda = 0.3, t = 1.0, dt = 0.1;
  const auto h_at = [&](double time) {
    return [&, time](double x) { return H0 * std::exp(-lambda * time) * std::cos(std::numbers::pi * x / (2 * L)) + B; };
  };
  for (const ProfileGrid& grid : {lab_grid, sim_grid}) {
    const auto before = sample(grid, h_at(t)), after = sample(grid, h_at(t + dt));
    for (double x : {5.0, 10.0, 22.3, 35.0}) {
      const double expected = H0 * (std::exp(-lambda * t) - std::exp(-lambda * (t + dt))) / dt * (2 * L / std::numbers::pi) *
                              std::sin(std::numbers::pi * x / (2 * L));
      EXPECT_NEAR(flux_at(grid, before, after, dt, x), expected, 1e-3 * std::abs(expected)) << "x = " << x;
    }
  }
}

// Axisymmetric: h = A(t) (1 - (r/L)²) + B; mass conservation gives
// q = -(dA/dt) (r/2 - r³/(4L²)); over the window dA/dt -> (A(t + dt) - A(t)) / dt exactly.
TEST(Flux, AxisymmetricParabolicDecayGivesTheAnalyticMeanFlux) {
  const double A0 = 10.0, B = 1.0, L = 40.0, lambda = 0.5, t = 0.4, dt = 0.1;
  const auto A = [&](double time) { return A0 * std::exp(-lambda * time); };
  for (ProfileGrid grid : {lab_grid, sim_grid}) {
    grid.geometry = Geometry::axisymmetric;
    const auto before = sample(grid, [&](double r) { return A(t) * (1 - r * r / (L * L)) + B; });
    const auto after = sample(grid, [&](double r) { return A(t + dt) * (1 - r * r / (L * L)) + B; });
    for (double r : {5.0, 15.0, 25.0, 35.0}) {
      const double expected = -(A(t + dt) - A(t)) / dt * (r / 2 - r * r * r / (4 * L * L));
      EXPECT_NEAR(flux_at(grid, before, after, dt, r), expected, 2e-3 * std::abs(expected)) << "r = " << r;
    }
  }
}

TEST(Flux, SignedFormGivesInwardFluxForAGrowingCentre) {
  ProfileGrid grid = sim_grid;
  grid.geometry = Geometry::axisymmetric;
  const auto before = sample(grid, [](double r) { return 10 - 0.2 * r; });
  const auto after = sample(grid, [](double r) { return 10.1 - 0.2 * r; });
  // -(1/(r dt)) * 0.1 * r²/2 = -0.05 r / dt (the centre gained volume: flux is inward).
  EXPECT_NEAR(flux_at(grid, before, after, 0.1, 10.0), -5.0, 1e-9);
}

TEST(Flux, ShortDropoutGapsAreBridgedAndLongOnesRefused) {
  const double dt = 0.1;
  const auto before = sample(lab_grid, [](double x) { return 20 - 0.4 * x; });
  auto after = sample(lab_grid, [](double x) { return 19.9 - 0.4 * x; });
  // Uniform lowering by 0.1 mm: q = 0.1 x / dt in the planar case.
  after[100] = after[101] = after[250] = std::nan("");
  EXPECT_NEAR(flux_at(lab_grid, before, after, dt, 20.0), 20.0, 1e-9);
  for (std::size_t i = 100; i < 140; ++i) after[i] = std::nan("");  // 2 mm gap
  EXPECT_TRUE(std::isnan(flux_at(lab_grid, before, after, dt, 20.0)));
  EXPECT_NEAR(flux_at(lab_grid, before, after, dt, 4.0), 4.0, 1e-9);  // the gap lies beyond r
}

// A sector's post (ProfileGrid::wall_radius_mm): its bins are empty in every frame, and
// the flux outside is that of a pile lowering uniformly outside the wall only,
// q = -(1/(r dt)) dh (r² - w²)/2 for a drop dh at r > w (mass conservation with no flux
// through the wall). Without the wall radius those empty bins are a 1.5 mm gap: NaN.
TEST(Flux, EmptyBinsInsideASectorsPostChangeByNothing) {
  ProfileGrid grid = sim_grid;  // bins of 0.5 mm from 0.25 mm
  grid.geometry = Geometry::axisymmetric;
  const double wall = 1.75, dt = 0.1, drop = 0.1;
  auto before = sample(grid, [](double r) { return 10 - 0.2 * r; });
  auto after = sample(grid, [&](double r) { return 10 - drop - 0.2 * r; });
  for (std::size_t i = 0; grid.r(i) < wall; ++i) before[i] = after[i] = std::nan("");
  EXPECT_TRUE(std::isnan(flux_at(grid, before, after, dt, 10.0)));
  grid.wall_radius_mm = wall;
  // The change is linear between bin centres: 0 at the last bin inside the wall (1.25 mm),
  // -drop at the first outside (1.75 mm) and beyond; its integral with weight r.
  const double first = grid.r(3);  // 1.75
  const double lowered = drop * (10.0 * 10.0 - first * first) / 2.0 +
                         drop * (first - grid.r(2)) * (2.0 * first + grid.r(2)) / 6.0;  // the ramp from 1.25 to 1.75
  EXPECT_NEAR(flux_at(grid, before, after, dt, 10.0), lowered / (10.0 * dt), 1e-9);
}

TEST(Transport, HeightAndSlopeFromTheMeanProfileAndVbarIsQOverH) {
  const auto before = sample(lab_grid, [](double x) { return 20 - 0.4 * x; });
  const auto after = sample(lab_grid, [](double x) { return 19.9 - 0.4 * x; });
  const TransportAt at = transport_at(lab_grid, before, after, 0.1, 20.0, 5.0);
  EXPECT_NEAR(at.h_mm, 11.95, 1e-9);  // mean of 12.0 and 11.9
  EXPECT_NEAR(at.slope.slope, 0.4, 1e-9);
  EXPECT_NEAR(at.q_mm2_s, 20.0, 1e-9);
  EXPECT_NEAR(at.v_bar_mm_s, 20.0 / 11.95, 1e-9);
}

}  // namespace
}  // namespace pileflow::analysis
