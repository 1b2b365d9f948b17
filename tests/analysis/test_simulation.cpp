// analyze_simulation on a synthetic series with a known flux and velocity profiles with a
// known exponential, and the files and proto messages it feeds.
#include <cmath>
#include <numbers>
#include <sstream>

#include <gtest/gtest.h>

#include "core/analysis/analysis.h"

namespace pileflow::analysis {
namespace {

constexpr double H0 = 8.0, B = 5.0, L = 40.0, lambda = 0.3;

double height(double x, double t) { return H0 * std::exp(-lambda * t) * std::cos(std::numbers::pi * x / (2 * L)) + B; }

ProfileSeries planar_series() {
  ProfileSeries s;
  s.grid = ProfileGrid{Geometry::planar, 0.25, 0.5, 80};
  for (int f = 0; f <= 100; ++f) {  // 2 s at 50 Hz
    const double t = f * 0.02;
    std::vector<double> h(80);
    for (std::size_t i = 0; i < 80; ++i) h[i] = height(s.grid.r(i), t);
    s.t_s.push_back(t);
    s.h_mm.push_back(std::move(h));
  }
  return s;
}

VelocityProfile exponential(double t, double r, double h, double v_t0, double h_s) {
  VelocityProfile p;
  p.t_a_s = t, p.t_b_s = t + 0.1, p.r_mm = r, p.h_mm = h;
  for (int k = 0; (k + 0.5) * 0.5 < h; ++k) p.bins.push_back({(k + 0.5) * 0.5, v_t0 * std::exp(-(k + 0.5) * 0.5 / h_s), 0.0, 20});
  return p;
}

TEST(AnalyzeSimulation, RowsAtTnWithAnalyticFluxAndFittedSurfaceFlow) {
  const ProfileSeries series = planar_series();
  SimulationOptions options;
  options.geometry = Geometry::planar;
  options.radii_mm = {10.0, 20.0, 30.0};
  options.v_vib_mm_s = 50.0;
  options.repose_slope = 0.45;
  std::vector<VelocityProfile> profiles;
  for (double t : measurement_times(0.0, 2.0, 0.1)) {
    const double frame_t = std::round(t / 0.02) * 0.02;
    for (double r : options.radii_mm) profiles.push_back(exponential(frame_t, r, height(r, frame_t), 2.0, 1.2));
  }
  const AnalysisResult result = analyze_simulation(series, profiles, options);

  // t_n = 0.1 sqrt(2)^n with t_n + 0.1 <= 2: n = 0..8, nine times, three radii each.
  ASSERT_EQ(result.measurements.size(), 27u);
  for (const auto& row : result.measurements) {
    // Mean flux over [t, t + dt] of the cosine decay (see test_slope_flux.cpp).
    const double t = row.t_s, dt = row.dt_s;
    const double q = H0 * (std::exp(-lambda * t) - std::exp(-lambda * (t + dt))) / dt * (2 * L / std::numbers::pi) *
                     std::sin(std::numbers::pi * row.r_mm / (2 * L));
    EXPECT_NEAR(row.q_mm2_s, q, 1e-3 * std::abs(q));
    EXPECT_NEAR(row.h_mm, 0.5 * (height(row.r_mm, t) + height(row.r_mm, t + dt)), 1e-2);
    EXPECT_NEAR(row.v_t0_mm_s, 2.0, 1e-6);
    EXPECT_NEAR(row.h_s_mm, 1.2, 1e-6);
  }
  EXPECT_NEAR(result.measurements[3].t_s, 0.14, 1e-12);  // frame nearest t_1 = 0.1414

  const std::string csv = measurements_csv(result.measurements);
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "t_s,r_mm,h_mm,slope,q_mm2_s,v_bar_mm_s,v_t0_mm_s,h_s_mm,v_t0_err_mm_s,slope_window_lowest_h_mm");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 28);

  proto::Result proto_result;
  fill_fits(result, proto_result);
  ASSERT_EQ(proto_result.fits_size(), 4);
  EXPECT_EQ(proto_result.fits(0).name(), "ndt_bulk");
  EXPECT_EQ(proto_result.fits(0).parameters(1).name(), "mu");
  EXPECT_EQ(proto_result.fits(1).name(), "ndt_bulk_mu_fixed");
  EXPECT_EQ(proto_result.fits(2).name(), "ndt_surface");
  EXPECT_EQ(proto_result.fits(2).parameters(0).name(), "c0");
  EXPECT_EQ(proto_result.fits(3).name(), "layer");
  EXPECT_EQ(proto_result.fits(3).points_used(), 27u);

  const nlohmann::json fits = fits_json(result);
  EXPECT_TRUE(fits["fits"].contains("layer"));
  EXPECT_EQ(fits["consistency"].size(), 27u);
}

TEST(AnalyzeSimulation, MissingValuesAreNaNNotNumbers) {
  const ProfileSeries series = planar_series();
  SimulationOptions options;
  options.radii_mm = {10.0, 45.0};  // 45 mm lies beyond the profile
  options.v_vib_mm_s = 50.0;
  options.repose_slope = 0.45;
  const AnalysisResult result = analyze_simulation(series, {}, options);
  for (const auto& row : result.measurements) {
    EXPECT_TRUE(std::isnan(row.v_t0_mm_s));  // no velocity profile recorded
    EXPECT_TRUE(std::isnan(row.h_s_mm));
    if (row.r_mm == 45.0) {
      EXPECT_TRUE(std::isnan(row.q_mm2_s) && std::isnan(row.h_mm));
    }
  }
  const std::string csv = measurements_csv(result.measurements);
  EXPECT_NE(csv.find("NaN"), std::string::npos);
  EXPECT_FALSE(result.fits.layer.ok);
  EXPECT_FALSE(result.fits.ndt_surface.ok);
}

TEST(AnalyzeSimulation, ProfilesCsvReadsBackAsALaboratoryFile) {
  const ProfileSeries series = planar_series();
  LabHeader header;
  header.frame_rate_hz = 50, header.amplitude_mm = 0.04, header.frequency_hz = 200, header.grain_diameter_mm = 0.5;
  header.repose_slope = 0.45, header.disk_radius_mm = 40;
  std::istringstream in(profiles_csv(series, header));
  const LabProfiles back = read_lab_profiles(in, "profiles.csv");
  EXPECT_EQ(back.series.grid.size, 80u);
  EXPECT_DOUBLE_EQ(back.series.grid.r(0), 0.25);
  EXPECT_EQ(back.series.h_mm[37][5], series.h_mm[37][5]);
  EXPECT_EQ(back.header.geometry, Geometry::planar);
}

}  // namespace
}  // namespace pileflow::analysis
