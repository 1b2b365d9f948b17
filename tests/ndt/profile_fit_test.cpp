// The profile calibration (core/ndt/calibrate.h) on profiles made by the continuum model
// itself with known c and mu: exact recovery without noise, recovery within the reported
// errors at about their nominal rate with grain-scale noise and dropouts over many seeds,
// and a message, not numbers, for data that cannot give c and mu.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <stdexcept>
#include <string>

#include "core/ndt/calibrate.h"
#include "core/ndt/solve.h"
#include "tests/ndt/ndt_test_support.h"

namespace pileflow::ndt {
namespace {

using analysis::Geometry;

// A small pile like the benchmark's DEM scene (R = 15 mm, 1 s at 50 Hz, 0.5 mm bins),
// started as a cone at 0.95 mu: it relaxes visibly and loses grains over the edge.
Problem small_pile(Geometry geometry) {
  Problem p = testing::reference_cone(geometry, 0.95);
  p.disk_radius_mm = 15.0;
  p.cells = 60;
  p.initial = Cone{0.95 * p.law.mu, p.disk_radius_mm};
  p.duration_s = 1.0;
  p.output_bin_mm = 0.5;  // one grain diameter of the reference alumina (physics §2)
  return p;
}

// Gaussian noise of sd noise_mm on every height (the first frame included: the fit starts
// from a noisy pile, as it does from a DEM profile), `dropout` of the heights missing at
// random, every 7th frame missing altogether and a band of 2 mm missing in every 3rd frame.
analysis::ProfileSeries observe(const analysis::ProfileSeries& truth, double noise_mm, double dropout,
                                unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_mm);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  analysis::ProfileSeries out;
  out.grid = truth.grid;
  for (std::size_t k = 0; k < truth.h_mm.size(); ++k) {
    if (k > 0 && k % 7 == 0) continue;
    std::vector<double> frame = truth.h_mm[k];
    for (std::size_t i = 0; i < frame.size(); ++i) {
      const double r = truth.grid.r(i);
      const bool band = k > 0 && k % 3 == 0 && r > 6.0 && r < 8.0;
      frame[i] = (k > 0 && (band || uniform(rng) < dropout)) ? std::nan("") : frame[i] + noise(rng);
    }
    out.t_s.push_back(truth.t_s[k]);
    out.h_mm.push_back(frame);
  }
  return out;
}

Problem started_elsewhere(Problem p) {
  p.law.c = 0.05;
  p.law.mu = 0.35;
  return p;
}

TEST(ProfileFit, RecoversExactParametersWithoutNoise) {
  for (Geometry geometry : {Geometry::planar, Geometry::axisymmetric}) {
    const Problem truth = small_pile(geometry);
    const Solution s = solve(truth);
    const ProfileFit fit = fit_profile(s.profiles, started_elsewhere(truth));
    ASSERT_TRUE(fit.ok) << fit.note;
    // The data are the model's own output on the same mesh and step. The fit restarts the
    // model from the first frame's bin averages (two cells per bin, interpolated back to the
    // cells) rather than from the exact cone, and that difference in the initial pile alone
    // moves the optimum: by 1.4e-4 to 4.2e-4 relative (measured), so 2e-3 is allowed.
    std::cout << "c " << fit.c << ", mu " << fit.mu << ", misfit " << fit.relative_l2 << ", model runs "
              << fit.solves << "\n";
    EXPECT_NEAR(fit.c, truth.law.c, 2e-3 * truth.law.c);
    EXPECT_NEAR(fit.mu, truth.law.mu, 2e-3 * truth.law.mu);
    EXPECT_LT(fit.relative_l2, 1e-3);
    EXPECT_GT(fit.relative_change, 0.1) << "the pile must flow for the test to mean anything";
    EXPECT_EQ(fit.frames, s.profiles.h_mm.size());
    std::size_t by_radius = 0, by_time = 0;
    for (const Misfit& m : fit.by_radius) by_radius += m.points;
    for (const Misfit& m : fit.by_time) by_time += m.points;
    EXPECT_EQ(by_radius, fit.points);
    EXPECT_EQ(by_time, fit.points);
  }
}

// Coverage: over seeds, the truth lies within one reported standard error about 68 % of
// the time and within two about 95 % (Gaussian errors). With 40 seeds the binomial spread
// of the one-sigma count is about 3, so the band below is about 2.5 spreads wide each way.
TEST(ProfileFit, ErrorsCoverTheTruthAtTheirNominalRate) {
  for (Geometry geometry : {Geometry::planar, Geometry::axisymmetric}) {
    const Problem truth = small_pile(geometry);
    const Solution s = solve(truth);
    constexpr unsigned kSeeds = 40;
    unsigned c_one = 0, mu_one = 0, c_two = 0, mu_two = 0, fitted = 0;
    double correlation = 0.0, misfit = 0.0, c_err = 0.0, mu_err = 0.0;
    for (unsigned seed = 1; seed <= kSeeds; ++seed) {
      const analysis::ProfileSeries data = observe(s.profiles, 0.25, 0.05, seed);
      const ProfileFit fit = fit_profile(data, started_elsewhere(truth));
      ASSERT_TRUE(fit.ok) << "seed " << seed << ": " << fit.note;
      ++fitted;
      const double zc = std::abs(fit.c - truth.law.c) / fit.c_err;
      const double zmu = std::abs(fit.mu - truth.law.mu) / fit.mu_err;
      c_one += zc <= 1.0;
      mu_one += zmu <= 1.0;
      c_two += zc <= 2.0;
      mu_two += zmu <= 2.0;
      correlation += fit.correlation / kSeeds;
      misfit += fit.relative_l2 / kSeeds;
      c_err += fit.c_err / truth.law.c / kSeeds;
      mu_err += fit.mu_err / truth.law.mu / kSeeds;
    }
    std::cout << (geometry == Geometry::planar ? "planar" : "axisymmetric") << ": within 1 se c " << c_one << "/"
              << fitted << ", mu " << mu_one << "/" << fitted << "; within 2 se c " << c_two << ", mu " << mu_two
              << "; mean relative se c " << c_err << ", mu " << mu_err << "; mean correlation " << correlation
              << "; mean misfit " << misfit << "\n";
    EXPECT_GE(c_one, 19u);
    EXPECT_LE(c_one, 35u);
    EXPECT_GE(mu_one, 19u);
    EXPECT_LE(mu_one, 35u);
    EXPECT_GE(c_two, 33u);
    EXPECT_GE(mu_two, 33u);
  }
}

TEST(ProfileFit, RefusesAPileThatDoesNotFlow) {
  const Problem truth = small_pile(Geometry::planar);
  const Solution s = solve(truth);
  analysis::ProfileSeries still = s.profiles;
  for (auto& frame : still.h_mm) frame = s.profiles.h_mm.front();
  const ProfileFit fit = fit_profile(observe(still, 0.25, 0.05, 7), truth);
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.note.find("do not determine c and mu"), std::string::npos) << fit.note;
}

TEST(ProfileFit, ReportsMuAtItsBound) {
  const Problem truth = small_pile(Geometry::planar);
  const Solution s = solve(truth);
  ProfileFitOptions options;
  options.mu_min = 0.6;  // above the true 0.45: the optimum is on the bound
  Problem start = truth;
  start.law.mu = 0.7;
  const ProfileFit fit = fit_profile(observe(s.profiles, 0.25, 0.05, 3), start, options);
  EXPECT_FALSE(fit.ok);
  EXPECT_TRUE(fit.note.find("lower bound") != std::string::npos ||
              fit.note.find("did not converge") != std::string::npos)
      << fit.note;
}

TEST(ProfileFit, ReportsALinearLawAsMuAtItsUpperBound) {
  // mu = 50 on slopes below 0.45: the divergence factor is 1 + 1e-4, a linear law v_bar = K s.
  Problem truth = small_pile(Geometry::planar);
  truth.law.mu = 50.0;
  truth.law.c = 0.1 * (50.0 / 0.45) * (50.0 / 0.45);  // the same K as c = 0.1 at mu = 0.45
  truth.initial = Cone{0.95 * 0.45, truth.disk_radius_mm};
  const Solution s = solve(truth);
  const ProfileFit fit = fit_profile(observe(s.profiles, 0.25, 0.05, 5), small_pile(Geometry::planar));
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.note.find("upper bound"), std::string::npos) << fit.note;
}

void expect_refusal(const analysis::ProfileSeries& data, const Problem& model, const std::string& words) {
  try {
    fit_profile(data, model);
    ADD_FAILURE() << "no error; expected one saying '" << words << "'";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(ProfileFit, UnusableDataGiveMessages) {
  const Problem truth = small_pile(Geometry::planar);
  const Solution s = solve(truth);

  analysis::ProfileSeries one_frame = s.profiles;
  one_frame.t_s.resize(1);
  one_frame.h_mm.resize(1);
  expect_refusal(one_frame, truth, "at least 2 frames");

  analysis::ProfileSeries other_grid = s.profiles;
  other_grid.grid.pitch_mm = 1.0;
  expect_refusal(other_grid, truth, "not the model's output grid");

  analysis::ProfileSeries off_sampling = s.profiles;
  off_sampling.t_s[3] += 0.007;
  expect_refusal(off_sampling, truth, "not on the model's sampling");

  analysis::ProfileSeries empty_start = s.profiles;
  for (double& h : empty_start.h_mm.front()) h = std::nan("");
  expect_refusal(empty_start, truth, "holds no pile");

  Problem bad_start = truth;
  bad_start.law.c = -1.0;
  expect_refusal(s.profiles, bad_start, "c = -1");
}

TEST(ProfileFit, EmptyBinsAsBareFloorOrMissing) {
  // A DEM profile marks an empty bin NaN; as bare floor it is a height of 0 that the model
  // must match, as missing it is left out.
  const Problem truth = small_pile(Geometry::planar);
  const Solution s = solve(truth);
  analysis::ProfileSeries data = s.profiles;
  std::size_t emptied = 0;
  for (auto& frame : data.h_mm) {
    for (double& h : frame) {
      if (h < 0.25) {
        h = std::nan("");
        ++emptied;
      }
    }
  }
  ASSERT_GT(emptied, 0u) << "the edge of the draining pile must thin below half a grain";
  ProfileFitOptions as_floor;
  as_floor.empty_bins = ProfileFitOptions::EmptyBins::bare_floor;
  const ProfileFit floor = fit_profile(data, truth, as_floor);
  const ProfileFit missing = fit_profile(data, truth);
  ASSERT_TRUE(floor.ok) << floor.note;
  ASSERT_TRUE(missing.ok) << missing.note;
  EXPECT_EQ(floor.points, missing.points + emptied);
  std::cout << "emptied " << emptied << ": as bare floor c " << floor.c << ", mu " << floor.mu << "; as missing c "
            << missing.c << ", mu " << missing.mu << "\n";
  EXPECT_NEAR(missing.c, truth.law.c, 2e-3 * truth.law.c);
  EXPECT_NEAR(missing.mu, truth.law.mu, 2e-3 * truth.law.mu);

  ProfileFitOptions no_edge;
  no_edge.edge_exclusion_mm = 2.0;
  const ProfileFit inner = fit_profile(s.profiles, truth, no_edge);
  const ProfileFit all = fit_profile(s.profiles, truth);
  EXPECT_EQ(all.points - inner.points, 4 * s.profiles.h_mm.size()) << "4 bins of 0.5 mm in the outer 2 mm";
  EXPECT_LE(inner.by_radius.back().position, truth.disk_radius_mm - 2.0);
}

}  // namespace
}  // namespace pileflow::ndt
