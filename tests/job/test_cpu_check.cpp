// The start-up check of the instruction set (core/util/cpu_check.h): the message a program
// stops with, and that the build's -march reaches the check and the provenance. The refusal
// itself needs a CPU without the build's features, which this machine is not; the message
// it prints is the one cpu_mismatch returns.
#include <gtest/gtest.h>

#include <string>

#include "core/util/build_info.h"
#include "core/util/cpu_check.h"

namespace pileflow::util {
namespace {

TEST(CpuCheck, MissingFeaturesAreNamedWithTheBuildAndTheRemedy) {
  const CpuFeature features[] = {{"avx2", false}, {"fma", true}, {"bmi2", false}};
  char message[512];
  ASSERT_TRUE(cpu_mismatch(features, 3, "x86-64-v3", message, sizeof message));
  const std::string text = message;
  EXPECT_NE(text.find("-march=x86-64-v3"), std::string::npos) << text;
  EXPECT_NE(text.find("lacks avx2, bmi2."), std::string::npos) << text;
  EXPECT_EQ(text.find("fma"), std::string::npos) << text;
  EXPECT_NE(text.find("PILEFLOW_ARCH= scripts/build"), std::string::npos) << text;
}

TEST(CpuCheck, NothingMissingIsNoMismatch) {
  const CpuFeature features[] = {{"avx2", true}, {"fma", true}};
  char message[512] = "untouched";
  EXPECT_FALSE(cpu_mismatch(features, 2, "x86-64-v3", message, sizeof message));
  EXPECT_FALSE(cpu_mismatch(features, 0, "", message, sizeof message));
  EXPECT_STREQ(message, "untouched");
}

TEST(CpuCheck, ThisBuildChecksWhatItsMarchNeeds) {
  CpuFeature features[kMaxCpuFeatures];
  const std::size_t count = build_cpu_features(features);
  const std::string march = build_march();
  if (march.empty()) {
    EXPECT_EQ(count, 0U) << "a build for any x86-64 needs nothing";
    EXPECT_EQ(build_info().flags.find("-march="), std::string::npos) << build_info().flags;
    return;
  }
  // The provenance names the instruction set, since the fits' last bits depend on it.
  EXPECT_NE(build_info().flags.find("-march=" + march), std::string::npos) << build_info().flags;
  if (march == "x86-64-v3") {
    std::string names;
    for (std::size_t k = 0; k < count; ++k) names += std::string(features[k].name) + " ";
    for (const char* needed : {"avx ", "avx2 ", "fma ", "bmi ", "bmi2 "}) {
      EXPECT_NE(names.find(needed), std::string::npos) << needed << "missing from " << names;
    }
  }
  // This test runs, so this CPU has them all.
  for (std::size_t k = 0; k < count; ++k) EXPECT_TRUE(features[k].present) << features[k].name;
}

}  // namespace
}  // namespace pileflow::util
