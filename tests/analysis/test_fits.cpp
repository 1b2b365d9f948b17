// The fits of SPEC §8 on synthetic data with known parameters and Gaussian noise: each
// recovers its parameters, and its one-sigma standard error covers the truth in about 68 %
// of 200 seeds (binomial sd 3.3 %; the band allows 3 sd).
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/analysis/fits.h"
#include "core/analysis/replicates.h"

namespace pileflow::analysis {
namespace {

constexpr double v_vib = 50.0;
constexpr int seeds = 200;
constexpr double coverage = 0.68, band = 0.10;

std::vector<TransportPoint> ndt_points(double c, double mu, double s_lo, double s_hi, int n, double sigma,
                                       std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<TransportPoint> points;
  for (int i = 0; i < n; ++i) {
    const double s = s_lo + (s_hi - s_lo) * i / (n - 1);
    points.push_back({s, 10.0, ndt_velocity(c, mu, v_vib, s) + noise(rng)});
  }
  return points;
}

TEST(NdtFit, ModelIsTheFormOfSpec8) {
  // (c v_vib / mu²) s / (1 - (s/mu)²) with c = 0.1, mu = 0.5, s = 0.25: 20 * 0.25 / 0.75.
  EXPECT_NEAR(ndt_velocity(0.1, 0.5, 50.0, 0.25), 20.0 * 0.25 / 0.75, 1e-12);
}

TEST(NdtFit, FreeFitRecoversCAndMuOnNoiselessData) {
  NdtFitOptions options{v_vib, 0.0, 0.3};
  const FitResult fit = fit_ndt_free(ndt_points(0.02, 0.5, 0.1, 0.45, 30, 0.0, 1), options);
  ASSERT_TRUE(fit.ok) << fit.note;
  EXPECT_NEAR(fit.parameters[0].value, 0.02, 1e-6);
  EXPECT_NEAR(fit.parameters[1].value, 0.5, 1e-6);
  EXPECT_EQ(fit.used.size(), 30u);
  EXPECT_NEAR(fit.slope_max, 0.45, 1e-12);
  EXPECT_NEAR(fit.model_at_reference, ndt_velocity(0.02, 0.5, v_vib, 0.3), 1e-6);
}

TEST(NdtFit, FreeFitErrorsCoverTheTruth) {
  int covered_c = 0, covered_mu = 0, covered_ref = 0;
  double correlation = 0.0;
  const double c = 0.02, mu = 0.5;
  NdtFitOptions options{v_vib, 0.0, 0.3};
  for (int seed = 0; seed < seeds; ++seed) {
    // sigma 0.1 mm/s against velocities 0.4 .. 10 mm/s.
    const FitResult fit = fit_ndt_free(ndt_points(c, mu, 0.1, 0.45, 30, 0.1, 100 + seed), options);
    ASSERT_TRUE(fit.ok) << fit.note;
    covered_c += std::abs(fit.parameters[0].value - c) < fit.parameters[0].std_error;
    covered_mu += std::abs(fit.parameters[1].value - mu) < fit.parameters[1].std_error;
    covered_ref += std::abs(fit.model_at_reference - ndt_velocity(c, mu, v_vib, 0.3)) < fit.model_at_reference_err;
    correlation += fit.correlation / seeds;
  }
  EXPECT_NEAR(covered_c / double(seeds), coverage, band);
  EXPECT_NEAR(covered_mu / double(seeds), coverage, band);
  EXPECT_NEAR(covered_ref / double(seeds), coverage, band);
  EXPECT_GT(std::abs(correlation), 0.5);  // c and mu are strongly correlated (SPEC §8)
}

TEST(NdtFit, MuFixedFitErrorsCoverTheTruthAndSteepPointsAreRefused) {
  int covered = 0;
  const double c = 0.02, mu = 0.45;
  NdtFitOptions options{v_vib, 0.0, std::nan("")};
  for (int seed = 0; seed < seeds; ++seed) {
    auto points = ndt_points(c, mu, 0.1, 0.42, 25, 0.1, 500 + seed);
    points.push_back({0.46, 10.0, 30.0});          // s >= mu
    points.push_back({0.30, 0.2, 1.0});            // too thin (min_h 0.5)
    points.push_back({std::nan(""), 10.0, 1.0});   // non-finite
    options.min_h_mm = 0.5;
    const FitResult fit = fit_ndt_mu_fixed(points, mu, options);
    ASSERT_TRUE(fit.ok);
    ASSERT_EQ(fit.refused.size(), 3u);
    EXPECT_EQ(fit.refused[0].reason, Refusal::slope_at_or_above_mu);
    EXPECT_EQ(fit.refused[1].reason, Refusal::too_thin);
    EXPECT_EQ(fit.refused[2].reason, Refusal::non_finite);
    EXPECT_EQ(fit.used.size(), 25u);
    covered += std::abs(fit.parameters[0].value - c) < fit.parameters[0].std_error;
  }
  EXPECT_NEAR(covered / double(seeds), coverage, band);
}

TEST(SurfaceFit, C0ErrorsCoverTheTruth) {
  int covered = 0;
  const double c0 = 0.06, mu = 0.47;
  for (int seed = 0; seed < seeds; ++seed) {
    const FitResult fit = fit_ndt_surface(ndt_points(c0, mu, 0.15, 0.4, 16, 0.3, 900 + seed), mu, {v_vib, 0.0, 0.3});
    ASSERT_TRUE(fit.ok);
    EXPECT_EQ(fit.parameters[0].name, "c0");
    covered += std::abs(fit.parameters[0].value - c0) < fit.parameters[0].std_error;
  }
  EXPECT_NEAR(covered / double(seeds), coverage, band);
}

TEST(LayerFit, AErrorsCoverTheTruthAndPredictionMatchesTheIntegral) {
  int covered = 0;
  const double a = 0.9;
  for (int seed = 0; seed < seeds; ++seed) {
    std::mt19937_64 rng(1300 + static_cast<std::uint64_t>(seed));
    std::normal_distribution<double> noise(0.0, 0.02);
    std::vector<LayerPoint> points;
    for (int i = 0; i < 20; ++i) {
      const double s = 0.1 + 0.3 * i / 19.0, h = 8.0;
      points.push_back({s, h, h * (a * s + noise(rng))});
    }
    const FitResult fit = fit_layer(points);
    ASSERT_TRUE(fit.ok);
    covered += std::abs(fit.parameters[0].value - a) < fit.parameters[0].std_error;
  }
  EXPECT_NEAR(covered / double(seeds), coverage, band);
  // v_bar_pred = (1/h) ∫_0^h v_t0 exp(-z/h_s) dz with h_s = a s h, by the midpoint rule.
  const double v_t0 = 3.0, s = 0.3, h = 10.0, h_s = a * s * h;
  double integral = 0.0;
  for (int k = 0; k < 100000; ++k) integral += v_t0 * std::exp(-(k + 0.5) * h / 100000 / h_s) * h / 100000;
  EXPECT_NEAR(v_bar_predicted(v_t0, a, s), integral / h, 1e-8);
}

TEST(Replicates, SpreadAndPooledFit) {
  const Spread s = spread({1.0, 2.0, 3.0, 4.0, std::nan("")});
  EXPECT_EQ(s.n, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_NEAR(s.sd, std::sqrt(5.0 / 3.0), 1e-12);  // sample sd of 1..4
  EXPECT_NEAR(s.se, std::sqrt(5.0 / 3.0) / 2.0, 1e-12);

  // Pooling three replicates of the same law: the pooled c is close to the truth and its
  // error about 1/sqrt(3) of a single run's.
  std::vector<AnalysisResult> runs(3);
  FitOptions options;
  options.v_vib_mm_s = v_vib;
  options.repose_slope = 0.5;
  for (std::size_t k = 0; k < 3; ++k) {
    for (const auto& p : ndt_points(0.02, 0.5, 0.1, 0.45, 20, 0.1, 40 + k)) {
      MeasurementRow row;
      row.slope = p.slope, row.h_mm = p.h_mm, row.v_bar_mm_s = p.velocity_mm_s;
      runs[k].measurements.push_back(row);
    }
    runs[k].fits = fit_measurements(runs[k].measurements, options);
  }
  const ReplicateSummary summary = combine_replicates(runs, options);
  const auto& c_spread = summary.spread.at("ndt_bulk_mu_fixed").at("c");
  EXPECT_EQ(c_spread.n, 3u);
  const auto& pooled = summary.pooled.ndt_bulk_mu_fixed;
  EXPECT_EQ(pooled.used.size(), 60u);
  EXPECT_NEAR(pooled.parameters[0].value, 0.02, 4 * pooled.parameters[0].std_error);
  EXPECT_NEAR(pooled.parameters[0].std_error / runs[0].fits.ndt_bulk_mu_fixed.parameters[0].std_error,
              1 / std::sqrt(3.0), 0.2);
}

}  // namespace
}  // namespace pileflow::analysis
