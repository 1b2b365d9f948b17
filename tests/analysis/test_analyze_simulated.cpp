// Simulated profile series through the real binaries: a job's profiles.csv (`pileflow run`)
// handed to `pileflow analyze`, the laboratory path. Two jobs:
// - the continuum model (SPEC §10) with a known law: its profiles give back its c; they
//   carry no surface texture, so there is nothing to pattern-match and no c0 may come out;
// - a small DEM pile (no known truth): the laboratory path on the job's own file with the
//   job's radii and slope window must give the job's own c (mu fixed to the repose slope),
//   and the refusals and warnings must be present and add up.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/job/spec.h"
#include "tests/support/shell.h"

namespace pileflow::analysis {
namespace {

namespace fs = std::filesystem;
using pileflow::testing::shell;

const std::string kPileflow = std::string(PILEFLOW_BUILD_DIR) + "/pileflow";

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name)
      : path(fs::temp_directory_path() / ("pileflow-" + name + "-" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

// What every `pileflow analyze --json` answer must hold together, whatever the data:
// each fit's used and refused rows partition the table; every refused surface row names
// its pattern-matching reason, and it is the reason recorded on that row's match; the
// JSON's counts are those lists' sizes; a row refused for a thin slope window has a pile
// thinner than min_h_grains (2) grains in its slope window.
void expect_consistent(const nlohmann::json& j, double grain_d_mm) {
  const auto& fits = j["analysis"]["fits"];
  const auto& rows = j["analysis"]["consistency"];
  const auto& matches = j["surface_velocity"];
  ASSERT_EQ(rows.size(), matches.size());
  for (const char* name : {"ndt_bulk_mu_fixed", "ndt_surface"}) {
    const auto& fit = fits[name];
    std::set<std::size_t> seen;
    for (const auto& i : fit["used"]) seen.insert(i.get<std::size_t>());
    for (const auto& r : fit["refused"]) {
      EXPECT_TRUE(seen.insert(r["index"].get<std::size_t>()).second) << name << ": row listed twice";
      EXPECT_FALSE(r["reason"].get<std::string>().empty());
    }
    EXPECT_EQ(seen.size(), rows.size()) << name;
    for (const auto& r : fit["refused"]) {
      if (r["reason"] != "slope window reaches thin pile") continue;
      EXPECT_LT(rows[r["index"].get<std::size_t>()]["slope_window_lowest_h_mm"].get<double>(), 2.0 * grain_d_mm);
    }
  }
  EXPECT_EQ(j["points_used"].get<std::size_t>(), fits["ndt_bulk_mu_fixed"]["used"].size());
  EXPECT_EQ(j["points_used_c0"].get<std::size_t>(), fits["ndt_surface"]["used"].size());
  EXPECT_EQ(j["points_refused_c0"].get<std::size_t>(), fits["ndt_surface"]["refused"].size());
  std::size_t match_refusals = 0;
  for (const auto& r : fits["ndt_surface"]["refused"]) {
    if (r["reason"] != "surface match refused") continue;
    ++match_refusals;
    const auto& match = matches[r["index"].get<std::size_t>()];
    EXPECT_EQ(r["detail"], match["refusal"]);
    EXPECT_TRUE(match["v_t0_mm_s"].is_null());
  }
  std::size_t refused_matches = 0;
  for (const auto& m : matches) {
    refused_matches += m["refusal"] != "none";
    if (m["refusal"] == "none") {
      EXPECT_TRUE(m["v_t0_mm_s"].is_number());
    }
  }
  EXPECT_EQ(match_refusals, refused_matches);
  ASSERT_TRUE(j["warnings"].is_array());
  if (j["points_used_c0"].get<std::size_t>() < 10) {  // LabOptions::min_surface_points
    bool warned = false;
    for (const auto& w : j["warnings"]) warned = warned || w.get<std::string>().starts_with("only ");
    EXPECT_TRUE(warned) << j["warnings"].dump();
  }
}

TEST(AnalyzeSimulated, ContinuumJobGivesBackItsCAndNoC0) {
  const TempDir dir("analyze-continuum");
  // Truth: the law the continuum model was run with (c = 0.05, mu = 0.45).
  const double c = 0.05, mu = 0.45;
  const auto job = shell(kPileflow + " run --preset paper-2d --set model=ndt --set ndt_c=0.05 --set ndt_mu=0.45"
                         " --set ndt_initial_slope=0.42 --json --out " + (dir.path / "job").string());
  ASSERT_EQ(job.status, 0) << job.out;
  const auto run = shell(kPileflow + " analyze " + (dir.path / "job" / "profiles.csv").string() + " --json --out " +
                         (dir.path / "analysis").string());
  ASSERT_EQ(run.status, 0) << run.out;
  const auto j = nlohmann::json::parse(run.out);
  EXPECT_DOUBLE_EQ(j["mu"].get<double>(), mu);  // the file's repose slope is the model's mu
  EXPECT_NEAR(j["c"].get<double>(), c, 0.05 * c);  // the 5 %
  expect_consistent(j, job::preset("paper-2d").grain_diameter_mm());
  // At r = 35 mm the slope window runs to the disk edge, where the pile thins to nothing:
  // those rows are refused for it, and no other radius is.
  std::size_t thin = 0;
  for (const auto& r : j["analysis"]["fits"]["ndt_bulk_mu_fixed"]["refused"]) {
    if (r["reason"] != "slope window reaches thin pile") continue;
    ++thin;
    EXPECT_DOUBLE_EQ(r["r_mm"].get<double>(), 35.0);
  }
  EXPECT_GT(thin, 0u);
  // The continuum profile has no grain-scale texture: no c0, and the warnings say why.
  EXPECT_TRUE(j["c0"].is_null());
  bool not_fitted = false;
  for (const auto& w : j["warnings"]) not_fitted = not_fitted || w.get<std::string>().starts_with("c0 could not be fitted");
  EXPECT_TRUE(not_fitted) << j["warnings"].dump();
  EXPECT_TRUE(fs::exists(dir.path / "analysis" / "surface_velocity.csv"));
}

TEST(AnalyzeSimulated, DemJobFileGivesTheJobsOwnCWithRefusalsAndWarnings) {
  const TempDir dir("analyze-dem");
  const auto job = shell(kPileflow + " run --preset small-2d --json --out " + (dir.path / "job").string());
  ASSERT_EQ(job.status, 0) << job.out;
  const auto summary = nlohmann::json::parse(job.out);
  // The job's radii, read from its own measurements.csv, and the preset's slope window.
  std::set<double> radii;
  {
    std::ifstream csv(dir.path / "job" / "measurements.csv");
    std::string line;
    std::getline(csv, line);
    while (std::getline(csv, line)) radii.insert(std::stod(line.substr(line.find(',') + 1)));
  }
  ASSERT_FALSE(radii.empty());
  std::ostringstream r_list;
  for (double r : radii) r_list << (r_list.tellp() > 0 ? "," : "") << r;
  const double slope_half_window = job::preset("small-2d").slope_half_window_mm();
  const auto run = shell(kPileflow + " analyze " + (dir.path / "job" / "profiles.csv").string() + " --json --r " +
                         r_list.str() + " --slope-half-window " + std::to_string(slope_half_window));
  ASSERT_TRUE(run.status == 0 || run.status == 1) << run.out;
  const auto j = nlohmann::json::parse(run.out);
  // A c that explains less than a constant (R^2 < 0, as on some histories of this short,
  // small pile) is still reported, and the exit status says it is no result
  // (docs/analysis.md): 1 then, 0 otherwise.
  EXPECT_EQ(run.status, j["c_ok"].get<bool>() && !(j["c_r_squared"].get<double>() < 0) ? 0 : 1) << run.out;
  expect_consistent(j, job::preset("small-2d").grain_diameter_mm());
  // Same profiles, radii, windows and mu: the same c as the job's own analysis (the file
  // keeps every digit of the heights).
  const auto& fits = summary["fits"];
  ASSERT_TRUE(fits["c_mu_fixed"].is_number()) << job.out;
  EXPECT_NEAR(j["c"].get<double>(), fits["c_mu_fixed"].get<double>(), 1e-9 * fits["c_mu_fixed"].get<double>());
  EXPECT_EQ(j["points_used"].get<std::size_t>(), fits["ndt_bulk_mu_fixed_points_used"].get<std::size_t>());
  EXPECT_DOUBLE_EQ(j["mu"].get<double>(), summary["repose_slope"].get<double>());

  // The file's header carries the job's analysis parameters: --job-parameters repeats the
  // job's analysis without retyping them, and gives the same c.
  const auto same = shell(kPileflow + " analyze " + (dir.path / "job" / "profiles.csv").string() +
                          " --json --job-parameters");
  ASSERT_EQ(same.status, run.status) << same.out;
  const auto k = nlohmann::json::parse(same.out);
  EXPECT_NEAR(k["c"].get<double>(), fits["c_mu_fixed"].get<double>(), 1e-9 * fits["c_mu_fixed"].get<double>());
  EXPECT_EQ(k["parameters"]["radii_from"], "the job's, from the file header");
  EXPECT_DOUBLE_EQ(k["parameters"]["slope_half_window_mm"].get<double>(), slope_half_window);
  // Radii beyond the 10 mm disk are refused, naming the value and the allowed range.
  const auto outside = shell(kPileflow + " analyze " + (dir.path / "job" / "profiles.csv").string() + " --r 5,15");
  EXPECT_EQ(outside.status, 2) << outside.out;
  EXPECT_NE(outside.out.find("--r 15 mm: outside the disk"), std::string::npos) << outside.out;
  EXPECT_NE(outside.out.find("allowed 0 < r < 10"), std::string::npos) << outside.out;
  // Without options: the study's radii scaled to this disk, said so, every row's c-fit
  // fate given.
  const auto plain = shell(kPileflow + " analyze " + (dir.path / "job" / "profiles.csv").string());
  EXPECT_NE(plain.out.find("analysis: r = 1.25,3.75,6.25,8.75 mm (the study's 5, 15, 25, 35 mm scaled to R = 10 mm)"),
            std::string::npos) << plain.out;
  EXPECT_NE(plain.out.find("--job-parameters repeats it"), std::string::npos) << plain.out;
  // The settled profile is one frame: refused with what it is for.
  const auto settled = shell(kPileflow + " analyze " + (dir.path / "job" / "settled_profile.csv").string());
  EXPECT_EQ(settled.status, 2) << settled.out;
  EXPECT_NE(settled.out.find("the settled pile before shaking"), std::string::npos) << settled.out;
}

}  // namespace
}  // namespace pileflow::analysis
