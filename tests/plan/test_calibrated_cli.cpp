// `pileflow run --calibrated-from DIR` and `pileflow plan` as a user calls them: the real
// binary (skipped when this build has not made it), on a hand-written source job.
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/support/shell.h"

#include "core/job/plan.h"
#include "core/job/spec.h"

namespace {

namespace fs = std::filesystem;

using Ran = pileflow::testing::CommandResult;
using pileflow::testing::shell;

const std::string kBinary = std::string(PILEFLOW_BUILD_DIR) + "/pileflow";

class CalibratedRun : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kBinary)) GTEST_SKIP() << kBinary << " is not built";
    dir_ = fs::temp_directory_path() / ("pileflow_calibrated_" + std::to_string(::getpid()));
    fs::create_directories(dir_ / "source");
    // A settled 2D pile on the small-2d grid: h = 0.3 (10 mm - r) at r = 0.25, 0.75, ... 9.75.
    std::ofstream csv(dir_ / "source" / "settled_profile.csv");
    csv << "# pileflow-profiles v1\n# geometry: planar\n# pixel_pitch_mm: 0.5\n# first_pixel_r_mm: 0.25\n"
           "# frame_rate_hz: 50\n# amplitude_mm: 0.04\n# frequency_hz: 200\n# grain_diameter_mm: 0.5\n"
           "# repose_slope: 0.35\n# disk_radius_mm: 10\nt_s";
    for (int i = 0; i < 20; ++i) csv << ",h_" << i;
    csv << "\n0";
    for (int i = 0; i < 20; ++i) csv << "," << 0.3 * (10.0 - (0.25 + 0.5 * i));
    csv << "\n";
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  void write_summary(const std::string& model, const std::string& fits) {
    std::ofstream(dir_ / "source" / "summary.json")
        << R"({"model": ")" << model << R"(", "dimension": 2, "repose_slope": 0.35, "v_vib_mm_s": 50.27, "fits": )"
        << fits << "}\n";
  }
  std::string source() const { return (dir_ / "source").string(); }
  fs::path dir_;
};

TEST_F(CalibratedRun, TakesTheFreeFit) {
  write_summary("dem", R"({"c": 0.08, "mu": 0.42, "c_mu_fixed": 0.05})");
  const Ran r = shell(kBinary + " run --preset small-2d --calibrated-from " + source() + " --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto s = nlohmann::json::parse(r.out);
  EXPECT_EQ(s["model"], "ndt");
  EXPECT_EQ(s["calibrated_from"]["fit"], "ndt_bulk");
  EXPECT_DOUBLE_EQ(s["calibrated_from"]["c"].get<double>(), 0.08);
  EXPECT_DOUBLE_EQ(s["calibrated_from"]["mu"].get<double>(), 0.42);
  EXPECT_DOUBLE_EQ(s["repose_slope"].get<double>(), 0.42);  // the continuum run reports its mu
}

TEST_F(CalibratedRun, FallsBackToMuFixedAtTheReposeSlope) {
  write_summary("dem", R"({"c": null, "mu": null, "c_mu_fixed": 0.05})");
  const Ran r = shell(kBinary + " run --preset small-2d --calibrated-from " + source() + " --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto s = nlohmann::json::parse(r.out);
  EXPECT_EQ(s["calibrated_from"]["fit"], "ndt_bulk_mu_fixed");
  EXPECT_DOUBLE_EQ(s["calibrated_from"]["c"].get<double>(), 0.05);
  EXPECT_DOUBLE_EQ(s["calibrated_from"]["mu"].get<double>(), 0.35);
}

TEST_F(CalibratedRun, StartsFromTheSettledProfile) {
  write_summary("dem", R"({"c": 0.08, "mu": 0.42})");
  const fs::path out = dir_ / "out";
  const Ran r = shell(kBinary + " run --preset small-2d --set ndt_initial=job:source --calibrated-from " + source() +
                      " --out " + out.string() + " --json");
  ASSERT_EQ(r.status, 0) << r.out;
  std::ifstream in(out / "profiles.csv");
  std::string line;
  std::vector<double> first;
  bool header = false;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      header = true;
      continue;
    }
    std::stringstream cells(line);
    std::string cell;
    std::getline(cells, cell, ',');
    EXPECT_EQ(std::stod(cell), 0.0);
    while (std::getline(cells, cell, ',')) first.push_back(std::stod(cell));
    break;
  }
  ASSERT_EQ(first.size(), 20u);
  // Linear samples are reproduced exactly on every bin but the first, where the profile is
  // flat (2.925) inside the first sample and linear beyond it: (2.925 + 0.3 (10 - 0.375)) / 2.
  EXPECT_NEAR(first[0], (2.925 + 2.8875) / 2.0, 1e-9);
  for (std::size_t i = 1; i < first.size(); ++i) EXPECT_NEAR(first[i], 0.3 * (10.0 - (0.25 + 0.5 * i)), 1e-9) << i;
}

TEST_F(CalibratedRun, RefusesWhatItCannotUse) {
  write_summary("dem", R"({"c": 0.08, "mu": 0.42})");
  const Ran both = shell(kBinary + " run --preset small-2d --set ndt_c=0.1 --calibrated-from " + source());
  EXPECT_NE(both.status, 0);
  EXPECT_NE(both.out.find("do not --set them too"), std::string::npos) << both.out;
  const Ran other_dimension = shell(kBinary + " run --preset small-3d --calibrated-from " + source());
  EXPECT_NE(other_dimension.status, 0);
  EXPECT_NE(other_dimension.out.find("2D and this one 3D"), std::string::npos) << other_dimension.out;
  write_summary("ndt", R"({"c": 0.08, "mu": 0.42})");
  const Ran not_dem = shell(kBinary + " run --preset small-2d --calibrated-from " + source());
  EXPECT_NE(not_dem.status, 0);
  EXPECT_NE(not_dem.out.find("come from a DEM job"), std::string::npos) << not_dem.out;
  write_summary("dem", R"({"c": null, "mu": null, "c_mu_fixed": null})");
  const Ran no_fit = shell(kBinary + " run --preset small-2d --calibrated-from " + source());
  EXPECT_NE(no_fit.status, 0);
  EXPECT_NE(no_fit.out.find("gave no c and mu"), std::string::npos) << no_fit.out;
  // The profile estimator needs the job's profiles.csv.
  const Ran no_profiles = shell(kBinary + " run --preset small-2d --calibrated-from " + source() + " --calibrate-on profile");
  EXPECT_NE(no_profiles.status, 0);
  EXPECT_NE(no_profiles.out.find("no profiles.csv"), std::string::npos) << no_profiles.out;
  const Ran bad_estimator = shell(kBinary + " run --preset small-2d --calibrated-from " + source() + " --calibrate-on bulk");
  EXPECT_NE(bad_estimator.status, 0);
  EXPECT_NE(bad_estimator.out.find("allowed profile or points"), std::string::npos) << bad_estimator.out;
  const Ran alone = shell(kBinary + " run --preset small-2d --calibrate-on points");
  EXPECT_NE(alone.status, 0);
  EXPECT_NE(alone.out.find("--calibrated-from"), std::string::npos) << alone.out;
}

// The profile estimator on a source whose h(r, t) the continuum model itself made with
// c = 0.1, mu = 0.45 (the source's summary claims a DEM job with a point fit of c = 0.08,
// mu = 0.42): the fit must give back the model's parameters, not the point fit's, and the
// point fit must miss those profiles by more.
TEST_F(CalibratedRun, FitsTheWholeProfile) {
  const fs::path made = dir_ / "made";
  const Ran model = shell(kBinary + " run --preset small-2d --set model=ndt --set ndt_c=0.1 --set ndt_mu=0.45 "
                                    "--set ndt_cells=100 --out " + made.string() + " --json");
  ASSERT_EQ(model.status, 0) << model.out;
  fs::copy_file(made / "profiles.csv", dir_ / "source" / "profiles.csv", fs::copy_options::overwrite_existing);
  write_summary("dem", R"({"c": 0.08, "mu": 0.42})");
  const Ran r = shell(kBinary + " run --preset small-2d --set ndt_cells=100 --calibrated-from " + source() +
                      " --calibrate-on profile --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto s = nlohmann::json::parse(r.out);
  const auto& cal = s["calibrated_from"];
  EXPECT_EQ(cal["estimator"], "profile");
  EXPECT_EQ(cal["fit"], "profile");
  // Not exact: the fit restarts the model from the binned first frame, not from the cone
  // (ProfileFit.RecoversExactParametersWithoutNoise measures that effect at a few 1e-4).
  EXPECT_NEAR(cal["c"].get<double>(), 0.1, 2e-4);
  EXPECT_NEAR(cal["mu"].get<double>(), 0.45, 9e-4);
  EXPECT_LT(cal["profile_relative_l2"].get<double>(), 2e-3);
  EXPECT_GT(cal["points"]["profile_relative_l2"].get<double>(), 10.0 * cal["profile_relative_l2"].get<double>());
  EXPECT_DOUBLE_EQ(s["repose_slope"].get<double>(), cal["mu"].get<double>());
  EXPECT_FALSE(cal["misfit_by_radius"].empty());
  EXPECT_FALSE(cal["misfit_by_time"].empty());
  const Ran human = shell(kBinary + " run --preset small-2d --set ndt_cells=100 --calibrated-from " + source() +
                          " --calibrate-on profile --calibrate-edge-mm 1");
  ASSERT_EQ(human.status, 0) << human.out;
  EXPECT_NE(human.out.find("misfit of h(r, t)"), std::string::npos) << human.out;
  EXPECT_NE(human.out.find("misfit by radius: 0.25 mm"), std::string::npos) << human.out;
  // The default stays the point fit, which records which estimator it was.
  const Ran points = shell(kBinary + " run --preset small-2d --set ndt_cells=100 --calibrated-from " + source() + " --json");
  ASSERT_EQ(points.status, 0) << points.out;
  const auto p = nlohmann::json::parse(points.out)["calibrated_from"];
  EXPECT_EQ(p["estimator"], "points");
  EXPECT_DOUBLE_EQ(p["c"].get<double>(), 0.08);
}

TEST(PlanCli, PrintsTheChoiceOfTheModel) {
  if (!fs::exists(kBinary)) GTEST_SKIP() << kBinary << " is not built";
  const Ran r = shell(kBinary + " plan --preset paper-2d --tolerance 0.3 --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto s = nlohmann::json::parse(r.out);
  const auto plan = pileflow::job::make_plan(pileflow::job::preset("paper-2d"), pileflow::job::PlanQuantity::profile,
                                             0.3, pileflow::job::default_plan_model());
  ASSERT_TRUE(plan.choice.has_value());
  EXPECT_EQ(s["choice"], plan.estimates[*plan.choice].label);
  ASSERT_EQ(s["fidelities"].size(), plan.estimates.size());
  const Ran c = shell(kBinary + " plan --preset paper-2d --quantity c --tolerance 0.01 --json");
  ASSERT_EQ(c.status, 0) << c.out;
  EXPECT_TRUE(nlohmann::json::parse(c.out)["choice"].is_null());
  const Ran bad = shell(kBinary + " plan --preset paper-2d --quantity slope");
  EXPECT_NE(bad.status, 0);
  EXPECT_NE(bad.out.find("allowed profile, c, mu"), std::string::npos) << bad.out;
}

}  // namespace
