// Sweeps: grid values, the Cartesian expansion with replicate seeds, and sweep files
// (the shipped study file among them).
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include <gtest/gtest.h>

#include "core/job/spec.h"
#include "core/job/sweep.h"

namespace pileflow::job {
namespace {

std::string refusal_of(const std::string& text) {
  try {
    parse_sweep_file(text, "s.json");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(Sweep, GridValuesTakeListsAndRangesWithTheEndIncluded) {
  EXPECT_EQ(grid_values("a", "1,2,,3"), (std::vector<std::string>{"1", "2", "3"}));
  // 0.1 + 2 * 0.1 is 0.30000000000000004: the end is kept within 1e-9 of a step.
  EXPECT_EQ(grid_values("a", "0.1:0.3:0.1"), (std::vector<std::string>{"0.1", "0.2", "0.3"}));
  EXPECT_THROW(grid_values("a", "1:0:0.1"), SpecError);
  EXPECT_THROW(grid_values("a", "0:1:0"), SpecError);
  EXPECT_THROW(grid_values("a", "0:1"), SpecError);
  EXPECT_THROW(grid_values("a", ","), SpecError);
}

TEST(Sweep, ExpandCrossesAxesInOrderWithReplicatesInnermost) {
  const proto::JobSpec base = preset("small-2d");
  const auto specs = expand_sweep(base, {{{{"restitution", {"0.7", "0.9"}}, {"amplitude_mm", {"0.03", "0.05"}}}, 2}});
  ASSERT_EQ(specs.size(), 8u);
  EXPECT_DOUBLE_EQ(specs[0].restitution(), 0.7);
  EXPECT_DOUBLE_EQ(specs[0].amplitude_mm(), 0.03);
  EXPECT_EQ(specs[0].seed(), base.seed());
  EXPECT_EQ(specs[1].seed(), base.seed() + 1);
  EXPECT_DOUBLE_EQ(specs[2].amplitude_mm(), 0.05);
  EXPECT_DOUBLE_EQ(specs[7].restitution(), 0.9);
  // A value the validator refuses is named before anything is sent.
  EXPECT_THROW(expand_sweep(base, {{{{"restitution", {"0.5", "1.5"}}}, 1}}), SpecError);
}

// The study's sweep as shipped: 3 restitutions x 3 vibration speeds at R = 40 mm with 5
// seeds, and R = 80 mm at the reference condition with 3, all from paper-2d.
TEST(Sweep, TheStudyFileExpandsToItsConditions) {
  const std::string path = std::string(PILEFLOW_SOURCE_DIR) + "/docs/study-2d/sweep.json";
  std::ifstream in(path);
  ASSERT_TRUE(in) << path;
  std::stringstream text;
  text << in.rdbuf();
  const auto sweep = parse_sweep_file(text.str(), path);
  const auto specs = expand_sweep(sweep.base, sweep.blocks);
  ASSERT_EQ(specs.size(), 3u * 3u * 5u + 3u);
  std::map<std::string, int> per_condition;
  for (const auto& s : specs) {
    EXPECT_EQ(s.preset(), "paper-2d");
    EXPECT_EQ(s.dimension(), 2u);
    const double v_vib = 2 * 3.14159265358979 * s.frequency_hz() * s.amplitude_mm();
    EXPECT_GE(v_vib, 30.0 - 0.5);
    EXPECT_LE(v_vib, 80.0 + 0.5);
    per_condition[format_number(s.restitution()) + " " + format_number(s.amplitude_mm()) + " " +
                  format_number(s.disk_radius_mm())]++;
  }
  EXPECT_EQ(per_condition.size(), 10u);
  for (const auto& [condition, n] : per_condition) {
    EXPECT_EQ(n, condition.find(" 80") != std::string::npos ? 3 : 5) << condition;
  }
  // The R = 80 mm runs are at the preset's reference condition.
  EXPECT_EQ(per_condition.count("0.8 0.04 80"), 1u);
  // Replicates have distinct seeds, so no two specs are the same job.
  std::set<std::string> hashes;
  for (const auto& s : specs) hashes.insert(spec_hash(s));
  EXPECT_EQ(hashes.size(), specs.size());
}

TEST(Sweep, FilesSetFixedFieldsAndKeepListFieldsWhole) {
  const auto sweep = parse_sweep_file(
      R"({"preset": "small-2d", "set": {"duration_s": 0.5, "analysis_r_mm": "3,5"},
          "grids": [{"grid": {"seed": "1:3:1", "analysis_r_mm": [2, 4]}}]})", "s.json");
  const auto specs = expand_sweep(sweep.base, sweep.blocks);
  ASSERT_EQ(specs.size(), 3u);
  for (const auto& s : specs) {
    EXPECT_DOUBLE_EQ(s.duration_s(), 0.5);
    ASSERT_EQ(s.analysis_r_mm_size(), 2);
    EXPECT_DOUBLE_EQ(s.analysis_r_mm(1), 4.0);
  }
  EXPECT_EQ(specs[2].seed(), 3u);
}

TEST(Sweep, FilesRefuseUnknownKeysAndBadValuesNamingThem) {
  EXPECT_NE(refusal_of("[1]").find("one JSON object"), std::string::npos);
  EXPECT_NE(refusal_of("{").find("is not JSON"), std::string::npos);
  EXPECT_NE(refusal_of(R"({"preset": "small-2d", "grid": []})").find("unknown key \"grid\""), std::string::npos);
  EXPECT_NE(refusal_of(R"({"grids": [{"grid": {}}]})").find("\"preset\""), std::string::npos);
  EXPECT_NE(refusal_of(R"({"preset": "small-2d"})").find("\"grids\""), std::string::npos);
  EXPECT_NE(refusal_of(R"({"preset": "small-2d", "grids": [{"grid": {}, "replicate": 2}]})")
                .find("unknown key \"replicate\""),
            std::string::npos);
  EXPECT_NE(refusal_of(R"({"preset": "small-2d", "grids": [{"grid": {"restitusion": [0.8]}}]})")
                .find("restitusion"),
            std::string::npos);
  EXPECT_NE(refusal_of(R"({"preset": "small-2d", "grids": [{"grid": {"seed": [1]}, "replicates": 0}]})")
                .find("replicates = 0"),
            std::string::npos);
  EXPECT_NE(refusal_of(R"({"preset": "small-2d", "grids": [{"grid": {"seed": {"a": 1}}}]})").find("seed"),
            std::string::npos);
  EXPECT_NE(refusal_of(R"({"preset": "paper-4d", "grids": [{"grid": {}}]})").find("paper-4d"), std::string::npos);
}

}  // namespace
}  // namespace pileflow::job
