// `pileflow analyze` on a generated file (tests/analysis/lab_generator.h), through the real
// binary: the JSON carries c0 near the file's truth, the refusals of the surface matches
// and the warnings; surface_velocity.csv records every interval's reason.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/analysis/lab_generator.h"
#include "tests/support/shell.h"

namespace pileflow::analysis {
namespace {

namespace fs = std::filesystem;

TEST(AnalyzeCli, ReportsC0WithRefusalsAndWarnsWhenTooFewSurfacePointsSurvive) {
  const fs::path dir = fs::temp_directory_path() / ("pileflow-analyze-cli-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const testing::LabFileSpec spec = testing::battery_spec(1);
  {
    std::ofstream file(dir / "profiles.csv");
    file << testing::generate_lab_file(spec).text;
  }
  const std::string binary = std::string(PILEFLOW_BUILD_DIR) + "/pileflow analyze ";
  const auto run = pileflow::testing::shell(binary + (dir / "profiles.csv").string() + " --json --out " + (dir / "out").string());
  ASSERT_EQ(run.status, 0) << run.out;
  const auto j = nlohmann::json::parse(run.out);
  // Truth: the generator's c0 = c * c0_over_c; 20 % as in the battery.
  EXPECT_NEAR(j["c0"].get<double>(), spec.c0(), 0.2 * spec.c0());
  EXPECT_TRUE(j["warnings"].is_array());
  EXPECT_EQ(j["warnings"].size(), 0u) << j["warnings"].dump();
  std::size_t refused = 0;
  for (const auto& m : j["surface_velocity"]) refused += m["refusal"] != "none";
  std::size_t refused_by_fit = 0;
  for (const auto& r : j["analysis"]["fits"]["ndt_surface"]["refused"]) {
    if (r["reason"] != "surface match refused") continue;
    ++refused_by_fit;
    EXPECT_TRUE(r.contains("detail"));
  }
  EXPECT_GT(refused, 0u);
  EXPECT_EQ(refused, refused_by_fit);
  std::ifstream csv(dir / "out" / "surface_velocity.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_NE(header.find("match_refusal"), std::string::npos);

  // Only r = 35 mm: too few surface points survive, and the text output says so.
  const auto edge = pileflow::testing::shell(binary + (dir / "profiles.csv").string() + " --r 35");
  EXPECT_NE(edge.out.find("WARNING: only"), std::string::npos) << edge.out;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pileflow::analysis
