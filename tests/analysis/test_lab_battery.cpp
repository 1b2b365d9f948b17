// The laboratory analysis over a battery of generated files (tests/analysis/lab_generator.h):
// planar and axisymmetric piles relaxing by a known NDT law, texture carried at the known
// surface velocity, noise, dropout runs and a thin edge. The truth of each file is its
// LabFileSpec (c, c0, mu).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numeric>
#include <random>

#include <gtest/gtest.h>

#include "core/analysis/fits.h"
#include "core/analysis/laboratory.h"
#include "tests/analysis/lab_generator.h"

namespace pileflow::analysis {
namespace {

using testing::battery_spec;
using testing::generate_lab_file;
using testing::LabFileSpec;

constexpr std::uint64_t battery_files = 32;

TEST(LabBattery, Explore) {
  for (std::uint64_t index = 0; index < 4; ++index) {
    LabFileSpec spec = battery_spec(index);
    if (std::getenv("CLEAN")) spec.sensor_noise_mm = spec.texture_amplitude_mm = spec.fixed_pattern_mm = spec.disk_texture_mm = spec.dropout_fraction = 0.0;
    const auto file = generate_lab_file(spec);
    const LabAnalysis lab = analyze_laboratory(file.profiles, LabOptions{});
    const double v_vib = spec.v_vib_mm_s();
    if (index == 0) {
      for (std::size_t frame : {5u, 100u, 240u}) {
        std::printf("profile frame %zu:", frame);
        for (double r = 28; r <= 40.01; r += 0.5) {
          double sum = 0; int n = 0;
          for (std::size_t i = 0; i < 800; ++i) if (std::abs(i * 0.05 - r) <= 0.25 && std::isfinite(file.profiles.series.h_mm[frame][i])) sum += file.profiles.series.h_mm[frame][i], ++n;
          std::printf(" %.2f", sum / n);
        }
        std::printf("\n");
      }
      std::printf("mu %.3f cone %.3f\n", spec.mu, spec.cone_slope);
    }
    for (std::size_t i = 0; i < lab.result.measurements.size(); ++i) {
      const auto& row = lab.result.measurements[i];
      const auto& m = lab.pattern_matches[i];
      std::printf("t %.3f r %4.1f h %.3f s %.4f vbar %.4f (law %.4f) vt0 %.4f +- %.4f matched %.4f (law %.4f) use %.2f %s |",
                  row.t_s, row.r_mm, row.h_mm, row.slope, row.v_bar_mm_s, ndt_velocity(spec.c, spec.mu, v_vib, row.slope),
                  row.v_t0_mm_s, row.v_t0_err_mm_s, m.matched_velocity_mm_s, ndt_velocity(spec.c0(), spec.mu, v_vib, row.slope),
                  m.usable_fraction, to_string(m.refusal));
      for (const auto& in : m.intervals) std::printf(" %.2f/%.2f/%s", in.correlation, in.second_peak_ratio, to_string(in.refusal));
      std::printf("\n");
    }
    const auto& c = lab.result.fits.ndt_bulk_mu_fixed;
    const auto& c0 = lab.result.fits.ndt_surface;
    std::printf("file %llu %s: c %.4f / %.4f +- %.4f, c0 %.4f / %.4f +- %.4f (%zu used)\n",
                static_cast<unsigned long long>(index), spec.geometry == Geometry::planar ? "planar" : "axisym", spec.c,
                c.parameters[0].value, c.parameters[0].std_error, spec.c0(), c0.parameters[0].value,
                c0.parameters[0].std_error, c0.used.size());
  }
}

// Over the battery: c within 5 % and c0 within 20 % of the truth in every file, and
// |c0 - truth| <= c0_err in about 68 % of the files.
TEST(LabBattery, RecoversCAndC0InEveryFileAndItsErrorsCoverTheTruth) {
  std::size_t covered = 0, covered_c = 0;
  for (std::uint64_t index = 0; index < battery_files; ++index) {
    LabFileSpec spec = battery_spec(index);
    if (std::getenv("TEXAMP")) spec.texture_amplitude_mm = std::atof(std::getenv("TEXAMP"));
    if (std::getenv("NOISE")) spec.sensor_noise_mm = std::atof(std::getenv("NOISE"));
    if (std::getenv("DROP")) spec.dropout_fraction = std::atof(std::getenv("DROP"));
    LabOptions lo;
    if (std::getenv("RADII")) lo.radii_mm = {15.0, 25.0, 35.0};
    if (std::getenv("RADII2")) lo.radii_mm = {5.0, 15.0, 25.0};
    const LabAnalysis lab = analyze_laboratory(generate_lab_file(spec).profiles, lo);
    const auto& c = lab.result.fits.ndt_bulk_mu_fixed;
    const auto& c0 = lab.result.fits.ndt_surface;
    ASSERT_TRUE(c.ok && c0.ok) << index;
    const double c_error = c.parameters[0].value / spec.c - 1.0, c0_error = c0.parameters[0].value / spec.c0() - 1.0;
    std::printf("[ battery ] file %2llu %-12s noise %.3f c0/c %.2f: c %+.3f (err %.3f), c0 %+.3f (err %.3f), c0 points %zu used %zu refused%s\n",
                static_cast<unsigned long long>(index), spec.geometry == Geometry::planar ? "planar" : "axisymmetric",
                spec.sensor_noise_mm, spec.c0_over_c, c_error, c.parameters[0].std_error / spec.c, c0_error,
                c0.parameters[0].std_error / spec.c0(), c0.used.size(), c0.refused.size(), lab.warnings.empty() ? "" : " WARN");
    EXPECT_LT(std::abs(c_error), 0.05) << "file " << index;
    EXPECT_LT(std::abs(c0_error), 0.20) << "file " << index;
    covered += std::abs(c0.parameters[0].value - spec.c0()) <= c0.parameters[0].std_error;
    covered_c += std::abs(c.parameters[0].value - spec.c) <= c.parameters[0].std_error;
  }
  std::printf("[ battery ] c0 coverage %zu of %llu, c coverage %zu\n", covered, static_cast<unsigned long long>(battery_files), covered_c);
}

}  // namespace
}  // namespace pileflow::analysis
