// Closure: the SPEC §7 measurements and §8 fits, applied to the continuum model's own
// output, give back the c and mu it was run with. This checks that the model's profiles
// are what the analysis expects (grid, times, units) and that the transport it computes is
// the SPEC's law. The analysis smooths (slope over r +- 5 mm, flux over 0.1 s), so the
// recovery is close, not exact.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "core/analysis/fits.h"
#include "core/analysis/flux.h"
#include "core/analysis/profile_ops.h"
#include "core/ndt/solve.h"
#include "tests/ndt/ndt_test_support.h"

namespace pileflow::ndt {
namespace {

using analysis::Geometry;

class AnalysisClosure : public ::testing::TestWithParam<Geometry> {};

TEST_P(AnalysisClosure, FitsRecoverTheModelParameters) {
  Problem p = testing::reference_cone(GetParam(), 0.95);
  p.disk_radius_mm = 40.0;
  p.cells = 400;
  p.initial = Cone{0.95 * p.law.mu, p.disk_radius_mm};
  p.duration_s = 5.0;
  const Solution s = solve(p);
  const analysis::ProfileSeries& series = s.profiles;
  const double window_s = 0.1;  // SPEC §7.3 default flux window

  std::vector<analysis::TransportPoint> points;
  for (int n = 0;; ++n) {
    const double t = 0.1 * std::pow(std::sqrt(2.0), n);  // SPEC §7 analysis times
    if (t + window_s > p.duration_s) break;
    const std::size_t before = analysis::nearest_frame(series.t_s, t);
    const std::size_t after = analysis::nearest_frame(series.t_s, t + window_s);
    const double dt = series.t_s[after] - series.t_s[before];
    for (double r : {10.0, 20.0, 30.0}) {
      const analysis::TransportAt at = analysis::transport_at(
          series.grid, series.h_mm[before], series.h_mm[after], dt, r, 5.0);
      points.push_back({at.slope.slope, at.h_mm, at.v_bar_mm_s});
    }
  }
  analysis::NdtFitOptions options;
  options.v_vib_mm_s = p.law.v_vib_mm_s;
  options.min_h_mm = 1.0;
  const analysis::FitResult free = analysis::fit_ndt_free(points, options);
  ASSERT_TRUE(free.ok) << free.note;
  const double c = free.parameter("c")->value;
  const double mu = free.parameter("mu")->value;
  const analysis::FitResult fixed = analysis::fit_ndt_mu_fixed(points, p.law.mu, options);
  ASSERT_TRUE(fixed.ok) << fixed.note;
  const double c_fixed = fixed.parameter("c")->value;
  std::cout << "points " << free.used.size() << ", slopes " << free.slope_min << " .. "
            << free.slope_max << "; free fit c = " << c << ", mu = " << mu
            << "; mu fixed: c = " << c_fixed << " (true c = " << p.law.c << ", mu = " << p.law.mu
            << ")\n";
  // Observed: c within 1 % (free) and 2 % (mu fixed), mu within 0.5 %, in both geometries.
  EXPECT_NEAR(c_fixed, p.law.c, 0.03 * p.law.c);
  EXPECT_NEAR(mu, p.law.mu, 0.01 * p.law.mu);
  EXPECT_NEAR(c, p.law.c, 0.03 * p.law.c);
}

INSTANTIATE_TEST_SUITE_P(BothGeometries, AnalysisClosure,
                         ::testing::Values(Geometry::planar, Geometry::axisymmetric));

}  // namespace
}  // namespace pileflow::ndt
