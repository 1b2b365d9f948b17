// The laboratory analysis over a battery of generated files (tests/analysis/lab_generator.h):
// planar and axisymmetric piles relaxing by a known NDT law, texture carried at the known
// surface velocity, noise, dropout runs and a thin edge. The truth of each file is its
// LabFileSpec (c, c0, mu).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numeric>
#include <random>

#include <gtest/gtest.h>

#include "core/analysis/fits.h"
#include "core/analysis/flux.h"
#include "core/analysis/laboratory.h"
#include "core/analysis/measurements.h"
#include "core/analysis/profile_ops.h"
#include "core/ndt/transport_law.h"
#include "tests/analysis/lab_generator.h"

namespace pileflow::analysis {
namespace {

using testing::battery_spec;
using testing::generate_lab_file;
using testing::LabFileSpec;

constexpr std::uint64_t battery_files = 32;

// Over the battery, with the default analysis (radii 5, 15, 25, 35 mm): c within 5 % and c0
// within 20 % of the truth in every file, and |c0 - truth| <= c0_err in about 68 % of the
// files. Rows whose slope window reaches pile thinner than two grains (at r = 35 mm the
// window runs to the disk edge, where the generated pile thins to nothing) are refused by
// the fits with their reason; the test checks that this is what happened to them.
TEST(LabBattery, RecoversCAndC0InEveryFileAndItsErrorsCoverTheTruth) {
  std::size_t covered = 0;
  double worst_c = 0.0, worst_c0 = 0.0;
  for (std::uint64_t index = 0; index < battery_files; ++index) {
    const LabFileSpec spec = battery_spec(index);
    const LabProfiles profiles = generate_lab_file(spec).profiles;
    const LabAnalysis lab = analyze_laboratory(profiles, LabOptions{});
    const auto& c = lab.result.fits.ndt_bulk_mu_fixed;
    const auto& c0 = lab.result.fits.ndt_surface;
    ASSERT_TRUE(c.ok && c0.ok) << index;
    const double c_error = c.parameters[0].value / spec.c - 1.0, c0_error = c0.parameters[0].value / spec.c0() - 1.0;
    std::size_t thin_window = 0;
    for (const auto& refused : c.refused) {
      if (refused.reason != Refusal::thin_slope_window) continue;
      ++thin_window;
      const auto& row = lab.result.measurements[refused.index];
      EXPECT_LT(row.slope_window_lowest_h_mm, 2.0 * spec.grain_d_mm) << "file " << index;
    }
    std::printf("[ battery ] file %2llu %-12s noise %.3f c0/c %.2f: c %+.3f (%zu used, %zu refused for a thin slope "
                "window), c0 %+.3f (err %.3f), c0 points %zu used %zu refused%s\n",
                static_cast<unsigned long long>(index), spec.geometry == Geometry::planar ? "planar" : "axisymmetric",
                spec.sensor_noise_mm, spec.c0_over_c, c_error, c.used.size(), thin_window, c0_error,
                c0.parameters[0].std_error / spec.c0(), c0.used.size(), c0.refused.size(), lab.warnings.empty() ? "" : " warned");
    EXPECT_LT(std::abs(c_error), 0.05) << "file " << index;
    EXPECT_LT(std::abs(c0_error), 0.20) << "file " << index;
    worst_c = std::max(worst_c, std::abs(c_error)), worst_c0 = std::max(worst_c0, std::abs(c0_error));
    covered += std::abs(c0.parameters[0].value - spec.c0()) <= c0.parameters[0].std_error;
  }
  std::printf("[ battery ] worst |c error| %.3f, worst |c0 error| %.3f\n", worst_c, worst_c0);
  // One standard error covers the truth with probability 0.68; over 32 files the count is
  // binomial, sd sqrt(32 0.68 0.32) = 2.6, so 21.8 +- 3 sd is 14..29.
  std::printf("[ battery ] c0 within one standard error of the truth in %zu of %llu files\n", covered,
              static_cast<unsigned long long>(battery_files));
  EXPECT_GE(covered, 14u);
  EXPECT_LE(covered, 29u);
}

// Why the r = 35 mm rows are refused, on the noiseless piles behind the battery (the
// continuum model's own cells, no texture or noise): near the disk edge the profile steepens
// as the pile thins, so the least-squares line over r +- 5 mm is steeper than the slope at
// r, and the law's steepness near mu magnifies that in the model's v_bar; the flux itself
// follows the law there (q/h against the law at the slope at r). At r = 25 mm neither bias
// is present and the slope window never reaches pile thinner than two grains.
TEST(LabBattery, SlopeWindowReachingTheThinningEdgeIsTooSteepWhileTheFluxFollowsTheLaw) {
  struct Sums {
    double n = 0, slope = 0, model = 0, flux = 0;
    std::size_t thin = 0;
  };
  std::map<double, Sums> at_radius;
  for (std::uint64_t index = 0; index < battery_files; ++index) {
    const LabFileSpec spec = battery_spec(index);
    const ProfileSeries cells = testing::relaxed_pile(spec).cell_profiles;
    const ndt::TransportLaw law{spec.c, spec.mu, spec.v_vib_mm_s()};
    for (double t : measurement_times(cells.t_s.front(), cells.t_s.back(), 0.1)) {
      const std::size_t a = nearest_frame(cells.t_s, t), b = nearest_frame(cells.t_s, t + 0.1);
      const std::vector<double> mean = mean_profile(cells.h_mm[a], cells.h_mm[b]);
      for (double r : {5.0, 25.0, 35.0}) {  // r = 5 mm printed for docs/analysis.md, not asserted
        const TransportAt at = transport_at(cells.grid, cells.h_mm[a], cells.h_mm[b], cells.t_s[b] - cells.t_s[a], r, 5.0);
        const double local = (value_at(cells.grid, mean, r - 0.1) - value_at(cells.grid, mean, r + 0.1)) / 0.2;
        Sums& sums = at_radius[r];
        sums.n += 1.0;
        sums.slope += at.slope.slope / local;
        sums.model += law.velocity(at.slope.slope) / law.velocity(local);
        sums.flux += at.v_bar_mm_s / law.velocity(local);
        sums.thin += at.slope.lowest_h_mm < 2.0 * spec.grain_d_mm;
      }
    }
  }
  for (const auto& [r, sums] : at_radius) {
    std::printf("[ measured ] r = %.0f mm, %.0f rows: LS slope / slope at r %.4f, law(LS slope) / law(slope at r) %.4f, "
                "q/h / law(slope at r) %.4f; slope window below 2 grains in %zu rows\n",
                r, sums.n, sums.slope / sums.n, sums.model / sums.n, sums.flux / sums.n, sums.thin);
  }
  const Sums& edge = at_radius[35.0];
  const Sums& inner = at_radius[25.0];
  // The flux follows the law at both radii (the generator's pile is the law's own).
  EXPECT_NEAR(edge.flux / edge.n, 1.0, 0.01);
  EXPECT_NEAR(inner.flux / inner.n, 1.0, 0.01);
  // At r = 25 mm the line's slope gives the law's v_bar (well inside the 5 %) and
  // no row is refused; at r = 35 mm it is biased by more than that, and every row is refused.
  EXPECT_NEAR(inner.model / inner.n, 1.0, 0.01);
  EXPECT_EQ(inner.thin, 0u);
  EXPECT_GT(edge.model / edge.n, 1.03);
  EXPECT_EQ(edge.thin, static_cast<std::size_t>(edge.n));
}

// Unrelated frames must not give a surface velocity: (a) each row's first frame matched
// against frames of a shuffled series (the same file, frames in random order, times kept),
// judged with the row's own q and v_bar; (b) a file whose texture does not move while the
// pile flows. At least 99 % of the matches must be refused. The rate of true matches kept
// is printed beside them (docs/analysis.md quotes all three).
TEST(LabBattery, MatchCriteriaRefuseUnrelatedFrames) {
  std::size_t rows = 0, true_kept = 0, shuffled_kept = 0, frozen_rows = 0, frozen_kept = 0;
  std::size_t true_below_pixel = 0, frozen_below_pixel = 0;
  std::size_t shuffled_intervals = 0, shuffled_over_threshold = 0, shuffled_intervals_kept = 0;
  for (std::uint64_t index = 0; index < 16; ++index) {
    LabFileSpec spec = battery_spec(index);
    const LabProfiles profiles = generate_lab_file(spec).profiles;
    const LabOptions options;
    const LabAnalysis lab = analyze_laboratory(profiles, options);

    LabProfiles shuffled = profiles;
    std::vector<std::size_t> order(profiles.series.t_s.size());
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), std::mt19937_64(index));
    for (std::size_t f = 0; f < order.size(); ++f) shuffled.series.h_mm[f] = profiles.series.h_mm[order[f]];
    for (const auto& row : lab.result.measurements) {
      ++rows;
      true_kept += std::isfinite(row.v_t0_mm_s);
      true_below_pixel += row.v_t0_refusal == to_string(MatchRefusal::below_pixel);
      // The first frame stays the row's own; every later frame is a random other one.
      const std::size_t frame = nearest_frame(profiles.series.t_s, row.t_s);
      LabProfiles probe = shuffled;
      probe.series.h_mm[frame] = profiles.series.h_mm[frame];
      PatternMatch m = match_surface(probe.series, frame, row.r_mm, pattern_options_at(profiles, options, row.r_mm));
      for (const auto& i : m.intervals) {
        ++shuffled_intervals;
        shuffled_over_threshold += i.correlation > options.pattern.threshold;
        shuffled_intervals_kept += i.kept;
      }
      judge_against_flux(m, row.q_mm2_s, row.v_bar_mm_s);
      shuffled_kept += std::isfinite(m.velocity_mm_s);
    }

    spec.texture_moves = false;
    const LabAnalysis frozen = analyze_laboratory(generate_lab_file(spec).profiles, options);
    for (const auto& row : frozen.result.measurements) {
      ++frozen_rows, frozen_kept += std::isfinite(row.v_t0_mm_s);
      frozen_below_pixel += row.v_t0_refusal == to_string(MatchRefusal::below_pixel);
    }
  }
  std::printf("[ measured ] true files: %zu of %zu surface velocities kept (%zu refused as below one pixel)\n",
              true_kept, rows, true_below_pixel);
  std::printf("[ measured ] shuffled frames: %zu of %zu intervals have f_cc > 0.4, %zu pass every interval criterion; "
              "%zu of %zu surface velocities kept\n", shuffled_over_threshold, shuffled_intervals, shuffled_intervals_kept,
              shuffled_kept, rows);
  std::printf("[ measured ] texture that does not move: %zu of %zu surface velocities kept (%zu refused as below one "
              "pixel)\n", frozen_kept, frozen_rows, frozen_below_pixel);
  EXPECT_LE(100 * shuffled_kept, rows);
  EXPECT_LE(100 * frozen_kept, frozen_rows);
  EXPECT_GE(2 * true_kept, rows);  // the criteria still keep most true matches
}

}  // namespace
}  // namespace pileflow::analysis
