// The cost/error model of `pileflow plan` (core/job/plan.h): its arithmetic against hand
// computation, the CSV it reads, and that the choice is the cheapest fidelity that meets
// the tolerance.
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include <gtest/gtest.h>

#include "core/job/plan.h"
#include "core/job/spec.h"

namespace pileflow::job {
namespace {

// E[D^2] and E[D^3] for D uniform on [a, b], written as the factored polynomials.
double mean_square(double a, double b) { return (a * a + a * b + b * b) / 3.0; }
double mean_cube(double a, double b) { return (a + b) * (a * a + b * b) / 4.0; }

TEST(PlanCost, GrainsOfTriangleAndCone) {
  const proto::JobSpec s2 = preset("small-2d");  // R 10 mm, slope 0.6, fill 0.75, d 0.5
  const double a = 0.5 / std::sqrt(2.0), b = 0.5;
  const double n2 = 0.75 * (10.0 * 10.0 * 0.6) / (std::numbers::pi / 4.0 * mean_square(a, b));
  EXPECT_NEAR(estimated_grains(s2), n2, 1e-9 * n2);
  EXPECT_NEAR(n2, 311.5, 0.1);  // the DEM filled 313 grains for this preset

  const proto::JobSpec s3 = preset("small-3d");  // R 5 mm, fill 0.55
  const double n3 = 0.55 * (std::numbers::pi * 125.0 * 0.6 / 3.0) / (std::numbers::pi / 6.0 * mean_cube(a, b));
  EXPECT_NEAR(estimated_grains(s3), n3, 1e-9 * n3);
  EXPECT_NEAR(n3, 1031.0, 1.0);  // the DEM filled 1026
}

TEST(PlanCost, TimeStepFromCollisionTime) {
  proto::JobSpec s = preset("small-2d");
  // t_col = pi / omega with omega^2 = 2 k - eta^2 and e = exp(-eta t_col) (m = 1) gives
  // t_col = sqrt(pi^2 + ln(e)^2) / sqrt(2 k); time unit sqrt(d/g).
  const double unit = std::sqrt(0.5 / 9800.0);
  const double ln_e = std::log(0.8);
  const double t_col = std::sqrt(std::numbers::pi * std::numbers::pi + ln_e * ln_e) / std::sqrt(2.0 * 1e4);
  EXPECT_NEAR(t_col, 0.0223, 1e-4);  // SPEC §3
  EXPECT_NEAR(dem_time_step_s(s), t_col * unit / 20.0, 1e-12);
  s.set_dt_fraction(40.0);
  s.set_stiffness_kn(1e5);
  const double t_col_stiff = std::sqrt(std::numbers::pi * std::numbers::pi + ln_e * ln_e) / std::sqrt(2.0 * 1e5);
  EXPECT_NEAR(dem_time_step_s(s), t_col_stiff * unit / 40.0, 1e-12);
  // settle 0.4 s + ramp 0.25 s + 1 s.
  EXPECT_NEAR(dem_steps(s, 0.4), 1.65 / (t_col_stiff * unit / 40.0), 1e-6);
}

TEST(PlanCost, ContinuumStepsDivideEachFrame) {
  proto::JobSpec s = preset("small-2d");  // 1 s at 50 Hz: 50 intervals of 20 ms, 4 steps of 5 ms each
  EXPECT_DOUBLE_EQ(ndt_steps(s), 200.0);
  s.set_sample_rate_hz(30.0);  // 33.3 ms intervals: 7 steps of 4.76 ms
  EXPECT_DOUBLE_EQ(ndt_steps(s), 210.0);
  s.set_duration_s(5.0);
  s.set_sample_rate_hz(50.0);
  EXPECT_DOUBLE_EQ(ndt_steps(s), 1000.0);
}

const char* kTable = R"csv(# a made-up table
label,model,dimension,dt_fraction,stiffness_kn,cells,ndt_dt_ms,initial,runs,grains,steps,settle_s,cpu_s,wall_s,h_l2_mean,h_l2_run,c,mu,c_err_mean,mu_err_mean,c_err_run,mu_err_run
a,dem,2,40,10000,,,,3,700,400000,0.5,20,30,0,0.10,0.03,0.3,0,0,0.30,0.05
b,dem,2,20,10000,,,,2,700,200000,0.3,8,9,0.02,0.12,0.03,0.3,0.01,0.01,0.40,0.06
c,dem,2,10,10000,,,,2,700,100000,0.4,5,6,0.05,0.20,0.03,0.3,0.1,0.1,0.50,0.20
d,dem,3,20,10000,,,,2,3000,100000,0.2,30,40,0,0.15,0.03,0.3,0,0,0.6,0.3
e,ndt,2,,,80,5,t0,1,0,200,,0.002,0.002,0.09,0.09,0.03,0.3,0.01,0.01,0.01,0.01
f,ndt,2,,,400,5,t0,1,0,200,,0.008,0.008,0.08,0.08,0.03,0.3,0.01,0.01,0.01,0.01
g,ndt,2,,,160,1.25,t0,1,0,800,,0.02,0.02,0.07,0.07,0.03,0.3,0.01,0.01,0.01,0.01
)csv";

TEST(PlanTable, RatesAreTotalsOverRows) {
  const PlanModel m = plan_model_from_csv(kTable);
  ASSERT_EQ(m.fidelities.size(), 6u);  // g (1.25 ms) is not a JobSpec fidelity
  // 2D: (3*700*4e5 + 2*700*2e5 + 2*700*1e5) / (3*20 + 2*8 + 2*5)
  EXPECT_NEAR(m.rates.dem_grain_steps_per_s_2d, (8.4e8 + 2.8e8 + 1.4e8) / 86.0, 1e-6);
  EXPECT_NEAR(m.rates.dem_grain_steps_per_s_3d, 2.0 * 3000 * 1e5 / 60.0, 1e-6);
  EXPECT_NEAR(m.rates.ndt_cell_steps_per_s, (80.0 * 200 + 400.0 * 200) / 0.010, 1e-6);
  EXPECT_NEAR(m.rates.dem_settle_s, (3 * 0.5 + 2 * 0.3 + 2 * 0.4 + 2 * 0.2) / 9.0, 1e-12);
  EXPECT_EQ(m.fidelities[0].dt_fraction, 40.0);
  EXPECT_EQ(m.fidelities[4].cells, 80u);
  EXPECT_DOUBLE_EQ(m.fidelities[1].c_error, 0.40);
}

// The benchmark also runs the continuum model calibrated on the whole h(r, t); a job's
// --calibrated-from fits points by default, so such a row is not a fidelity the plan offers,
// and its time does not enter the continuum rate.
TEST(PlanTable, ProfileCalibratedRowsAreNotOffered) {
  const char* table = R"csv(label,model,dimension,dt_fraction,stiffness_kn,cells,ndt_dt_ms,initial,runs,grains,steps,settle_s,cpu_s,wall_s,h_l2_mean,h_l2_run,c,mu,c_err_mean,mu_err_mean,c_err_run,mu_err_run,calibration
a,dem,2,20,10000,,,,3,700,200000,0.5,8,9,0,0.10,0.03,0.3,0,0,0.30,0.05,
e,ndt,2,,,80,5,t0,1,0,200,0,0.002,0.002,0.24,0.24,0.03,0.3,0.01,0.01,0.01,0.01,points
p,ndt,2,,,80,5,t0,1,0,200,0,0.5,0.5,0.09,0.09,0.6,1.0,6.9,1.6,6.9,1.6,profile
)csv";
  const PlanModel m = plan_model_from_csv(table);
  ASSERT_EQ(m.fidelities.size(), 2u);
  EXPECT_DOUBLE_EQ(m.fidelities[1].profile_error, 0.24);
  EXPECT_NEAR(m.rates.ndt_cell_steps_per_s, 80.0 * 200 / 0.002, 1e-6);
}

TEST(PlanTable, MalformedRowNamesItsLine) {
  const std::string bad = std::string(kTable) + "h,dem,4,20,1e4,,,,1,1,1,0,1,1,0,0,0,0,0,0,0,0\n";
  try {
    plan_model_from_csv(bad);
    FAIL() << "a dimension 4 row was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("line 10"), std::string::npos) << e.what();
  }
  EXPECT_THROW(plan_model_from_csv("model,dimension\ndem,2\n"), std::invalid_argument);
}

TEST(PlanChoice, CheapestMeetingTolerance) {
  const PlanModel m = plan_model_from_csv(kTable);
  const proto::JobSpec spec = preset("small-2d");
  const Plan p = make_plan(spec, PlanQuantity::profile, 0.15, m);
  ASSERT_EQ(p.estimates.size(), 5u);  // the 3D row is left out
  // DEM at t_col/20: grains * (settle + ramp + duration) / dt / rate.
  const auto& dem20 = p.estimates[1];
  EXPECT_EQ(dem20.label, "dem dt=t_col/20 kn=1e4");
  const double dt = dem_time_step_s(spec);
  const double expected_work = estimated_grains(spec) * (m.rates.dem_settle_s + 0.25 + 1.0) / dt;
  EXPECT_NEAR(dem20.work, expected_work, 1e-6 * expected_work);
  EXPECT_NEAR(dem20.wall_s, expected_work / m.rates.dem_grain_steps_per_s_2d, 1e-9);
  // NDT at 80 cells: 80 * 200 cell-steps.
  EXPECT_EQ(p.estimates[3].label, "ndt 80 cells");
  EXPECT_NEAR(p.estimates[3].wall_s, 80.0 * 200.0 / m.rates.ndt_cell_steps_per_s, 1e-15);
  // Errors 0.10, 0.12, 0.20, 0.09, 0.08: the cheapest at or under 0.15 is NDT 80 cells.
  ASSERT_TRUE(p.choice.has_value());
  EXPECT_EQ(p.estimates[*p.choice].label, "ndt 80 cells");

  // 0.085: only the 400-cell grid (0.08) qualifies.
  const Plan tight = make_plan(spec, PlanQuantity::profile, 0.085, m);
  ASSERT_TRUE(tight.choice.has_value());
  EXPECT_EQ(tight.estimates[*tight.choice].label, "ndt 400 cells");
  // Below every error: nothing.
  EXPECT_FALSE(make_plan(spec, PlanQuantity::profile, 0.01, m).choice.has_value());
}

TEST(PlanChoice, ContinuumCannotAnswerForCOrMu) {
  const PlanModel m = plan_model_from_csv(kTable);
  const proto::JobSpec spec = preset("small-2d");
  const Plan p = make_plan(spec, PlanQuantity::c, 0.45, m);
  for (const auto& e : p.estimates) EXPECT_EQ(e.applicable, e.fidelity.model == proto::MODEL_DEM) << e.label;
  // c errors 0.30 (t_col/40), 0.40 (t_col/20), 0.50: within 0.45 the cheaper is t_col/20.
  ASSERT_TRUE(p.choice.has_value());
  EXPECT_EQ(p.estimates[*p.choice].label, "dem dt=t_col/20 kn=1e4");
  const Plan mu = make_plan(spec, PlanQuantity::mu, 0.3, m);
  ASSERT_TRUE(mu.choice.has_value());
  EXPECT_EQ(mu.estimates[*mu.choice].label, "dem dt=t_col/10 kn=1e4");
}

TEST(PlanChoice, ThreeDimensionalJobUsesItsRows) {
  const PlanModel m = plan_model_from_csv(kTable);
  const proto::JobSpec spec = preset("small-3d");
  const Plan p = make_plan(spec, PlanQuantity::profile, 1.0, m);
  ASSERT_EQ(p.estimates.size(), 1u);
  EXPECT_NEAR(p.estimates[0].wall_s,
              estimated_grains(spec) * dem_steps(spec, m.rates.dem_settle_s) / m.rates.dem_grain_steps_per_s_3d, 1e-9);
}

// A made-up sector comparison after the table above (bench_speed_vs_error --sectors): on
// a 15 mm disk the whole pile (one run 0.02 from the others' mean, c 0.10) and 180 and 60
// degree sectors; on a 30 mm disk a 60 degree sector only.
const char* kSectors = R"csv(label,model,dimension,dt_fraction,stiffness_kn,cells,ndt_dt_ms,initial,runs,grains,steps,settle_s,cpu_s,wall_s,h_l2_mean,h_l2_run,c,mu,c_err_mean,mu_err_mean,c_err_run,mu_err_run,calibration,sector_deg,disk_radius_mm
w15,dem,3,20,10000,,,,3,20000,100000,0.3,400,400,0,0.020,0.02,0.2,0,0,0.10,0.05,,0,15
s180,dem,3,20,10000,,,,3,10000,100000,0.3,240,240,0.015,0.025,0.02,0.2,0.05,0.02,0.12,0.06,,180,15
s60,dem,3,20,10000,,,,3,3300,100000,0.3,99,99,0.050,0.060,0.02,0.2,,,,,,60,15
w30,dem,3,20,10000,,,,2,160000,100000,0.3,3200,3200,0,0.015,0.02,0.2,0,0,0.08,0.04,,0,30
s60,dem,3,20,10000,,,,2,26000,100000,0.3,650,650,0.010,0.018,0.02,0.2,0.03,0.01,0.09,0.05,,60,30
)csv";

const FidelityEstimate* find_estimate(const Plan& p, const std::string& label) {
  for (const auto& e : p.estimates) {
    if (e.label == label) return &e;
  }
  return nullptr;
}

TEST(PlanSectors, ComparisonRowsAreSectorsNotRates) {
  const PlanModel plain = plan_model_from_csv(kTable);
  const PlanModel m = plan_model_from_csv(std::string(kTable) + kSectors);
  // The whole-pile rows of the comparison are references, not fidelities; no row of it
  // counts in the rates.
  ASSERT_EQ(m.fidelities.size(), plain.fidelities.size() + 3);
  EXPECT_EQ(m.rates.dem_grain_steps_per_s_3d, plain.rates.dem_grain_steps_per_s_3d);
  EXPECT_EQ(m.rates.dem_settle_s, plain.rates.dem_settle_s);
  const MeasuredFidelity& s180 = m.fidelities[plain.fidelities.size()];
  EXPECT_EQ(s180.sector_deg, 180.0);
  EXPECT_EQ(s180.measured_radius_mm, 15.0);
  EXPECT_DOUBLE_EQ(s180.profile_bias, 0.015);
  EXPECT_DOUBLE_EQ(s180.profile_spread, 0.020);
  EXPECT_DOUBLE_EQ(s180.c_spread, 0.10);
  // CPU per grain-step: 240 / (1e4 * 1e5) against 400 / (2e4 * 1e5).
  EXPECT_DOUBLE_EQ(s180.relative_grain_step_cost, (240.0 / 1e9) / (400.0 / 2e9));
  // A sector row before its disk's whole-pile row cannot be read.
  const std::string orphan = std::string(kSectors).substr(0, std::string(kSectors).find("\n") + 1) +
                             "s90,dem,3,20,10000,,,,1,5000,100000,0.3,1,1,0,0,0,0,0,0,0,0,,90,15\n";
  EXPECT_THROW(plan_model_from_csv(orphan), std::invalid_argument);
}

TEST(PlanSectors, OfferedOnlyWithinTheWholePilesSpread) {
  const PlanModel m = plan_model_from_csv(std::string(kTable) + kSectors);
  // paper-3d, R = 40 mm: 180 from the 15 mm disk (bias 0.015 <= 0.020), 60 from the 30 mm
  // disk (0.010 <= 0.015).
  const proto::JobSpec paper = preset("paper-3d");
  ASSERT_GE(paper.disk_radius_mm(), 30.0);
  const Plan p = make_plan(paper, PlanQuantity::profile, 0.5, m);
  const FidelityEstimate* s180 = find_estimate(p, "dem dt=t_col/20 kn=1e4 sector 180 deg");
  const FidelityEstimate* s60 = find_estimate(p, "dem dt=t_col/20 kn=1e4 sector 60 deg");
  const FidelityEstimate* whole = find_estimate(p, "dem dt=t_col/20 kn=1e4");
  ASSERT_TRUE(s180 && s60 && whole);
  EXPECT_TRUE(s180->applicable) << s180->note;
  EXPECT_TRUE(s60->applicable) << s60->note;
  EXPECT_EQ(s60->fidelity.measured_radius_mm, 30.0);
  EXPECT_DOUBLE_EQ(s60->error, 0.018);
  EXPECT_EQ(s60->spec.sector_deg(), 60.0);
  EXPECT_EQ(whole->spec.sector_deg(), 0.0);
  // A sixth of the grain-steps at the measured relative cost.
  const double relative = (650.0 / 2.6e9) / (3200.0 / 1.6e10);
  EXPECT_NEAR(s60->work, whole->work / 6.0, 1e-9 * whole->work);
  EXPECT_NEAR(s60->wall_s, whole->wall_s / 6.0 * relative, 1e-9 * whole->wall_s);
  ASSERT_TRUE(p.choice.has_value());
  EXPECT_EQ(p.estimates[*p.choice].label, s60->label);

  const auto on_disk = [&](double radius_mm, PlanQuantity quantity) {
    proto::JobSpec spec = paper;
    spec.set_disk_radius_mm(radius_mm);
    return make_plan(spec, quantity, 0.5, m);
  };
  const auto expect_listed_not_offered = [](const Plan& plan, const std::string& label, const std::string& why) {
    const FidelityEstimate* e = find_estimate(plan, label);
    ASSERT_TRUE(e) << label;
    EXPECT_FALSE(e->applicable) << label;
    EXPECT_NE(e->note.find(why), std::string::npos) << e->note;
  };
  const std::string label60 = "dem dt=t_col/20 kn=1e4 sector 60 deg";
  const std::string label180 = "dem dt=t_col/20 kn=1e4 sector 180 deg";

  // On a 20 mm disk the 60 degree sector speaks from the 15 mm comparison: 0.050 off
  // against a spread of 0.020, so it is listed and not offered.
  const Plan q = on_disk(20.0, PlanQuantity::profile);
  expect_listed_not_offered(q, label60, "beyond its seed spread");
  ASSERT_TRUE(q.choice.has_value());
  EXPECT_EQ(q.estimates[*q.choice].label, label180);

  // For c the 15 mm 60 degree fit failed (empty), and 180 is off by 0.05 <= 0.10.
  const Plan c = on_disk(20.0, PlanQuantity::c);
  expect_listed_not_offered(c, label60, "fit failed");
  EXPECT_TRUE(find_estimate(c, label180)->applicable);

  // Below the smallest measured disk: not measured there.
  expect_listed_not_offered(on_disk(12.0, PlanQuantity::profile), label180, "measured only on disks of R = 15 mm");

  // A 2D job sees no sector.
  for (const auto& e : make_plan(preset("small-2d"), PlanQuantity::profile, 0.5, m).estimates) {
    EXPECT_EQ(e.fidelity.sector_deg, 0.0) << e.label;
  }
}

TEST(PlanTable, BuiltInMatchesBenchmarkFile) {
  std::ostringstream text;
  for (const char* name : {"speed_vs_error.csv", "sector_vs_whole.csv"}) {
    std::ifstream in(std::string(PILEFLOW_SOURCE_DIR) + "/bench/" + name);
    ASSERT_TRUE(in) << "bench/" << name << " is missing";
    text << in.rdbuf();
  }
  const PlanModel file = plan_model_from_csv(text.str());
  const PlanModel built_in = default_plan_model();
  ASSERT_EQ(file.fidelities.size(), built_in.fidelities.size());
  ASSERT_FALSE(file.fidelities.empty());
  EXPECT_DOUBLE_EQ(file.rates.dem_grain_steps_per_s_2d, built_in.rates.dem_grain_steps_per_s_2d);
  EXPECT_DOUBLE_EQ(file.rates.ndt_cell_steps_per_s, built_in.rates.ndt_cell_steps_per_s);
  EXPECT_DOUBLE_EQ(file.rates.dem_settle_s, built_in.rates.dem_settle_s);
  for (std::size_t i = 0; i < file.fidelities.size(); ++i) {
    EXPECT_EQ(file.fidelities[i].cells, built_in.fidelities[i].cells);
    EXPECT_DOUBLE_EQ(file.fidelities[i].dt_fraction, built_in.fidelities[i].dt_fraction);
    EXPECT_DOUBLE_EQ(file.fidelities[i].profile_error, built_in.fidelities[i].profile_error);
    EXPECT_DOUBLE_EQ(file.fidelities[i].sector_deg, built_in.fidelities[i].sector_deg);
    EXPECT_DOUBLE_EQ(file.fidelities[i].profile_bias, built_in.fidelities[i].profile_bias);
    EXPECT_DOUBLE_EQ(file.fidelities[i].relative_grain_step_cost, built_in.fidelities[i].relative_grain_step_cost);
  }
  EXPECT_DOUBLE_EQ(file.rates.dem_grain_steps_per_s_3d, built_in.rates.dem_grain_steps_per_s_3d);
}

}  // namespace
}  // namespace pileflow::job
