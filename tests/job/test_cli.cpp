// The local runner as a user calls it: the real `pileflow` binary.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/support/shell.h"

namespace {

namespace fs = std::filesystem;

using Ran = pileflow::testing::CommandResult;
using pileflow::testing::shell;

const std::string kBinary = std::string(PILEFLOW_BUILD_DIR) + "/pileflow";

TEST(Cli, SceneRunWritesTrajectoryAndEnergy) {
  const fs::path dir = fs::temp_directory_path() / ("pileflow_cli_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "scene.json") << R"({"dimension": 2, "gravity": 1.0, "duration": 0.5,
    "output_interval": 0.1, "grains": [{"x": [0, 0, 1.2], "d": 1.0}, {"x": [0, 0, 0], "d": 1.0, "floor": true}]})";
  const Ran r = shell(kBinary + " run --scene " + (dir / "scene.json").string() + " --out " + (dir / "out").string() + " --json");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto summary = nlohmann::json::parse(r.out);
  for (const char* key : {"grains_initial", "grains_removed", "steps", "simulated_s", "wall_s", "grain_steps_per_s",
                          "state_hash", "files"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  EXPECT_TRUE(fs::exists(dir / "out" / "trajectory.csv"));
  EXPECT_TRUE(fs::exists(dir / "out" / "energy.csv"));
  fs::remove_all(dir);
}

TEST(Cli, RefusedValuesNameFieldValueAndRange) {
  const Ran bad_value = shell(kBinary + " run --preset small-2d --set dt_fraction=4 --json");
  EXPECT_EQ(bad_value.status, 2);
  EXPECT_NE(bad_value.out.find("dt_fraction = 4"), std::string::npos) << bad_value.out;
  EXPECT_NE(bad_value.out.find("allowed [10"), std::string::npos) << bad_value.out;
  const Ran no_frequency = shell(kBinary + " run --preset small-2d --set frequency_hz=0");
  EXPECT_EQ(no_frequency.status, 2);
  EXPECT_NE(no_frequency.out.find("frequency_hz = 0"), std::string::npos) << no_frequency.out;
  EXPECT_NE(no_frequency.out.find("when amplitude_mm > 0"), std::string::npos) << no_frequency.out;
  const Ran bad_key = shell(kBinary + " run --preset small-2d --set shaking=1");
  EXPECT_EQ(bad_key.status, 2);
  EXPECT_NE(bad_key.out.find("shaking"), std::string::npos) << bad_key.out;
  const Ran bad_preset = shell(kBinary + " run --preset huge-2d");
  EXPECT_EQ(bad_preset.status, 2);
  EXPECT_NE(bad_preset.out.find("small-2d"), std::string::npos) << bad_preset.out;
}

// A job chooses its contact law with --set: the Hertz-Mindlin pile builds, settles and
// vibrates, and is a different run from the linear one.
TEST(Cli, HertzMindlinJobRuns) {
  const std::string common = " run --preset small-2d --set duration_s=0.2 --json";
  const Ran hertz = shell(kBinary + common + " --set contact_law=hertz_mindlin --set youngs_modulus=1e6");
  ASSERT_EQ(hertz.status, 0) << hertz.out;
  const Ran linear = shell(kBinary + common);
  ASSERT_EQ(linear.status, 0) << linear.out;
  const auto hash = [](const std::string& out) {
    const auto at = out.find("\"state_hash\":\"");
    return at == std::string::npos ? std::string() : out.substr(at + 14, 16);
  };
  EXPECT_EQ(hash(hertz.out).size(), 16U) << hertz.out;
  EXPECT_NE(hash(hertz.out), hash(linear.out));
  EXPECT_NE(hertz.out.find("\"settled\":true"), std::string::npos) << hertz.out;
}

// Our own formats refuse a key they do not know, naming it: a JobSpec file and a scene.
// --export-lammps for a job LAMMPS has no counterpart of is refused before the run (it was
// once refused only once the pile had settled, or never for the Hertz-Mindlin law), and
// nothing is written.
TEST(Cli, LammpsExportRefusedUpFront) {
  const fs::path dir = fs::temp_directory_path() / ("pileflow_cli_lmp_" + std::to_string(::getpid()));
  const std::string run = kBinary + " run --preset small-2d --export-lammps " + (dir / "lmp").string();
  const Ran hertz = shell(run + " --set contact_law=hertz_mindlin --set youngs_modulus=1e6");
  EXPECT_EQ(hertz.status, 2) << hertz.out;
  EXPECT_NE(hertz.out.find("contact_law = linear"), std::string::npos) << hertz.out;
  EXPECT_NE(hertz.out.find("not hertz_mindlin"), std::string::npos) << hertz.out;
  const Ran sector = shell(kBinary + " run --preset small-3d --set disk_radius_mm=10 --set sector_deg=90 --export-lammps " +
                           (dir / "lmp").string());
  EXPECT_EQ(sector.status, 2) << sector.out;
  EXPECT_NE(sector.out.find("sector_deg = 0"), std::string::npos) << sector.out;
  const Ran ndt = shell(run + " --set model=ndt --set ndt_c=0.05 --set ndt_mu=0.3");
  EXPECT_EQ(ndt.status, 2) << ndt.out;
  EXPECT_NE(ndt.out.find("model = dem"), std::string::npos) << ndt.out;
  EXPECT_FALSE(fs::exists(dir / "lmp"));
  fs::remove_all(dir);
}

TEST(Cli, UnknownKeysInSpecAndSceneFilesAreRefusedByName) {
  const fs::path dir = fs::temp_directory_path() / ("pileflow_cli_keys_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "spec.json") << R"({"dimension": 2, "diskRadiusMm": 10, "durration_s": 1})";
  const Ran spec = shell(kBinary + " run --spec " + (dir / "spec.json").string() + " --json");
  EXPECT_NE(spec.status, 0);
  EXPECT_NE(spec.out.find("durration_s"), std::string::npos) << spec.out;
  // A Hertz-Mindlin key without naming that law: the linear law does not read it.
  std::ofstream(dir / "scene.json") << R"({"dimension": 3, "contact": {"youngs_modulus": 1e6},
    "grains": [{"x": [0, 0, 1.2], "d": 1.0}]})";
  const Ran scene = shell(kBinary + " run --scene " + (dir / "scene.json").string() + " --json");
  EXPECT_NE(scene.status, 0);
  EXPECT_NE(scene.out.find("contact.youngs_modulus"), std::string::npos) << scene.out;
  fs::remove_all(dir);
}

}  // namespace

namespace {

// `files` names what was written: nothing without --out; with it, every listed file exists
// (summary.json included). The continuum model runs in milliseconds.
TEST(Cli, RunListsOnlyTheFilesItWrote) {
  const std::string job = kBinary + " run --preset paper-2d --set model=ndt --set ndt_c=0.05 --set ndt_mu=0.3 --json";
  const Ran without = shell(job);
  ASSERT_EQ(without.status, 0) << without.out;
  EXPECT_EQ(nlohmann::json::parse(without.out)["files"], nlohmann::json::array());
  const fs::path dir = fs::temp_directory_path() / ("pileflow_cli_files_" + std::to_string(::getpid()));
  const Ran with = shell(job + " --out " + dir.string());
  ASSERT_EQ(with.status, 0) << with.out;
  const auto files = nlohmann::json::parse(with.out)["files"];
  EXPECT_NE(std::find(files.begin(), files.end(), "summary.json"), files.end()) << files.dump();
  for (const auto& file : files) EXPECT_TRUE(fs::exists(dir / file.get<std::string>())) << file;
  fs::remove_all(dir);
}

}  // namespace
