// A 3D job as a periodic sector (sector_deg; its refusals are in test_spec.cpp): built in
// the wedge with the share of grains its volume predicts, the same on one and two threads,
// resumed from a checkpoint to the uninterrupted bits, and profiled like the whole pile.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "core/analysis/lab_file.h"
#include "core/job/run.h"
#include "core/job/spec.h"

namespace pileflow::job {
namespace {

proto::JobSpec sector_spec(double degrees) {
  proto::JobSpec s = preset("small-3d");
  s.set_disk_radius_mm(8.0);
  s.set_duration_s(0.05);
  s.set_settle_max_s(0.2);
  s.set_sector_deg(degrees);
  return s;
}

// The fill's volume: the cone's wedge outside the post, as a share of the whole cone.
double wedge_share(const proto::JobSpec& s) {
  const double R = s.disk_radius_mm(), post = sector_post_radius_mm(s);
  const auto part = [&](double r) { return R * r * r / 2.0 - r * r * r / 3.0; };
  const double angle = s.sector_deg() * std::numbers::pi / 180.0;
  return angle * (part(R) - part(post)) / (2.0 * std::numbers::pi * part(R));
}

// The first profile's height (mm) in bin `bin` of profiles.csv; NaN where the bin is empty.
double first_profile_height(const std::string& csv, std::size_t bin) {
  std::istringstream in(csv);
  return analysis::read_lab_profiles(in, "profiles.csv").series.h_mm.at(0).at(bin);
}

TEST(SectorJob, HoldsItsShareOfTheGrainsAndRunsLikeTheWholePile) {
  const proto::JobSpec sector = sector_spec(90);
  proto::JobSpec whole = sector;
  whole.set_sector_deg(0);
  RunOptions one, two;
  two.threads = 2;
  two.parallel_minimum = 0;
  std::vector<std::string> checkpoints;
  Hooks hooks;
  hooks.checkpoint = [&](std::string&& bytes) { checkpoints.push_back(std::move(bytes)); };
  hooks.checkpoint_every = std::chrono::duration<double>(1e-9);
  const Output a = run(sector, hooks, one);
  const Output b = run(sector, {}, two);
  const Output full = run(whole, {}, one);
  EXPECT_EQ(a.result.state_hash(), b.result.state_hash());
  EXPECT_EQ(a.files.at("fits.json"), b.files.at("fits.json"));
  EXPECT_EQ(a.summary.value("sector_deg", 0.0), 90.0) << "the outputs say a sector was simulated";
  EXPECT_FALSE(full.summary.contains("sector_deg"));
  ASSERT_GT(checkpoints.size(), 4U);
  RunOptions resume;
  resume.resume = &checkpoints[checkpoints.size() / 2];
  EXPECT_EQ(run(sector, {}, resume).result.state_hash(), a.result.state_hash());

  // Grains in proportion to the fill's volume (the same packing fraction in both); the
  // faces' margins, a grain radius each, take a little more.
  const double share = static_cast<double>(a.result.grains_initial()) / static_cast<double>(full.result.grains_initial());
  EXPECT_NEAR(share, wedge_share(sector), 0.15 * wedge_share(sector)) << a.result.grains_initial() << " of "
                                                                       << full.result.grains_initial();
  // The profile averages the wedge as the whole pile's averages the circle: finite at the
  // analysis radii, and its volume (scaled to the disk) near the grains' volume over the
  // packing fraction, as the whole pile's is.
  // Bins of one grain diameter (0.5 mm): r = 4.25 mm is bin 8; the post empties the first two.
  const double h_sector = first_profile_height(a.files.at("profiles.csv"), 8);
  const double h_whole = first_profile_height(full.files.at("profiles.csv"), 8);
  EXPECT_TRUE(std::isfinite(h_sector) && h_sector > 0.0) << h_sector;
  EXPECT_TRUE(std::isnan(first_profile_height(a.files.at("profiles.csv"), 0))) << "a height inside the post";
  // One seed each: the heights differ by the seed spread (a few per cent, bench/RESULTS.md).
  EXPECT_NEAR(h_sector, h_whole, 0.1 * h_whole);
  ASSERT_TRUE(a.summary.contains("mass_balance")) << a.summary.dump();
  const double packing_sector = a.summary["mass_balance"]["packing_fraction_start"];
  const double packing_whole = full.summary["mass_balance"]["packing_fraction_start"];
  EXPECT_NEAR(packing_sector, packing_whole, 0.1 * packing_whole);
}

}  // namespace
}  // namespace pileflow::job
