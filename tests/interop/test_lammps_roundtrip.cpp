// A pile exported by `pileflow run --export-lammps`, run in LAMMPS (Debian package lammps,
// scripts/setup), and its dump analysed by `pileflow analyze --format lammps-dump`: the
// same scene analysed both ways, ours from our own grains and ours from LAMMPS's dump.
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/analysis/lab_file.h"
#include "tests/support/shell.h"

namespace pileflow::interop {
namespace {

namespace fs = std::filesystem;

// profiles.csv through the reader every profile file goes through (empty bins are NaN, and
// every frame has every bin, trailing empty ones included).
analysis::ProfileSeries read_profiles(const fs::path& path) {
  std::ifstream in(path);
  return analysis::read_lab_profiles(in, path.string()).series;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(LammpsRoundTrip, ExportedPileRunsInLammpsAndItsDumpAnalysesLikeOurOwnRun) {
  ASSERT_EQ(pileflow::testing::shell("command -v lmp").status, 0) << "lmp not found: scripts/setup installs lammps";
  const fs::path dir = fs::temp_directory_path() / ("pileflow-lammps-roundtrip-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string pileflow = std::string(PILEFLOW_BUILD_DIR) + "/pileflow ";
  // small-2d, 0.3 s after the ramp: ours with the export of the settled pile.
  const auto ours = pileflow::testing::shell(pileflow + "run --preset small-2d --set duration_s=0.3 --json --out " +
                                             (dir / "ours").string() + " --export-lammps " + (dir / "lmp").string());
  ASSERT_EQ(ours.status, 0) << ours.out;
  const auto our_summary = nlohmann::json::parse(ours.out);

  // LAMMPS runs the script as written: the ramp and the 0.3 s.
  const auto lmp = pileflow::testing::shell("cd " + (dir / "lmp").string() + " && lmp -in in.pile -log log.lammps -screen none");
  ASSERT_EQ(lmp.status, 0) << lmp.out << read_text(dir / "lmp" / "log.lammps");
  ASSERT_TRUE(fs::exists(dir / "lmp" / "dump.pile.gz"));

  // The script's header names the analyse command; run it as a user would.
  std::ifstream script(dir / "lmp" / "in.pile");
  std::string line, analyse;
  while (std::getline(script, line)) {
    if (line.rfind("# Analyse: pileflow ", 0) == 0) analyse = line.substr(std::string("# Analyse: pileflow ").size());
  }
  ASSERT_FALSE(analyse.empty());
  const auto theirs = pileflow::testing::shell("cd " + (dir / "lmp").string() + " && " + pileflow + analyse +
                                               " --json --out " + (dir / "theirs").string());
  ASSERT_EQ(theirs.status, 0) << theirs.out;
  const auto their_summary = nlohmann::json::parse(theirs.out);
  EXPECT_EQ(their_summary["source"], "lammps-dump");
  // The same JSON fields as our own run's summary (run-only ones aside).
  for (const auto& [key, value] : our_summary["fits"].items()) EXPECT_TRUE(their_summary["fits"].contains(key)) << key;

  // The dump's first frame is the exported pile itself, written back by LAMMPS at step 0:
  // profiled by the same code it must give our settled profile and repose slope exactly
  // (to the 17 digits of the dump).
  const analysis::ProfileSeries settled_ours = read_profiles(dir / "ours" / "settled_profile.csv");
  const analysis::ProfileSeries settled_theirs = read_profiles(dir / "theirs" / "settled_profile.csv");
  ASSERT_EQ(settled_ours.h_mm.size(), 1u);
  ASSERT_EQ(settled_theirs.h_mm.size(), 1u);
  ASSERT_EQ(settled_ours.h_mm[0].size(), settled_theirs.h_mm[0].size());
  for (std::size_t i = 0; i < settled_ours.h_mm[0].size(); ++i) {
    if (std::isnan(settled_ours.h_mm[0][i])) EXPECT_TRUE(std::isnan(settled_theirs.h_mm[0][i])) << i;
    else EXPECT_NEAR(settled_theirs.h_mm[0][i], settled_ours.h_mm[0][i], 1e-12) << i;
  }
  EXPECT_NEAR(their_summary["repose_slope"].get<double>(), our_summary["repose_slope"].get<double>(), 1e-12);

  // The vibrated frames: the same instants (ours samples at the step nearest k / 50 Hz,
  // the script dumps at the step nearest the same time: within one time step), and the
  // same profiles up to the chaotic divergence of two codes with different round-off
  // (and no tangential history handed over): the mean |dh| over the bins at every frame
  // stays below half a grain diameter, the profile's own bin resolution (bins of one d).
  const analysis::ProfileSeries a = read_profiles(dir / "ours" / "profiles.csv");
  const analysis::ProfileSeries b = read_profiles(dir / "theirs" / "profiles.csv");
  ASSERT_EQ(a.t_s.size(), b.t_s.size());
  ASSERT_GE(a.t_s.size(), 15u);  // 0.3 s at 50 Hz
  const double dt_s = our_summary["simulated_s"].get<double>() / our_summary["steps"].get<double>();
  const double d_mm = 0.5;
  for (std::size_t k = 0; k < a.t_s.size(); ++k) {
    EXPECT_NEAR(a.t_s[k], b.t_s[k], dt_s) << k;
    double sum = 0.0;
    std::size_t n = 0;
    ASSERT_EQ(a.h_mm[k].size(), b.h_mm[k].size()) << k;
    for (std::size_t i = 0; i < a.h_mm[k].size(); ++i) {
      if (std::isnan(a.h_mm[k][i]) || std::isnan(b.h_mm[k][i])) continue;
      sum += std::abs(a.h_mm[k][i] - b.h_mm[k][i]);
      ++n;
    }
    ASSERT_GT(n, 10u) << k;
    const double mean_abs = sum / static_cast<double>(n);
    std::printf("t = %.3f s: mean |h_ours - h_lammps| = %.3f mm over %zu bins\n", a.t_s[k], mean_abs, n);
    EXPECT_LT(mean_abs, 0.5 * d_mm) << "t = " << a.t_s[k];
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pileflow::interop
