// job::run end to end in process: determinism across thread counts, checkpoint/resume
// and interruption give the uninterrupted result, cancel, and the continuum model path.
#include <gtest/gtest.h>

#include <cmath>

#include "core/dem/scene.h"
#include "core/job/dem_job.h"
#include "core/job/run.h"
#include "core/job/spec.h"

namespace pileflow::job {
namespace {

proto::JobSpec short_spec(int dimension) {
  proto::JobSpec s = preset(dimension == 2 ? "small-2d" : "small-3d");
  s.set_duration_s(0.2);
  s.set_settle_max_s(0.3);
  return s;
}

std::string fits_of(const Output& out) { return out.files.at("fits.json"); }

class Run : public ::testing::TestWithParam<int> {};

TEST_P(Run, SameResultForOneAndTwoThreads) {
  proto::JobSpec spec = short_spec(GetParam());
  spec.set_duration_s(0.05);
  spec.set_settle_max_s(0.1);
  RunOptions one, two;
  one.threads = 1;
  two.threads = 2;
  two.parallel_minimum = 0;  // thread even this small pile
  const Output a = run(spec, {}, one);
  const Output b = run(spec, {}, two);
  EXPECT_EQ(a.result.state_hash(), b.result.state_hash());
  EXPECT_EQ(fits_of(a), fits_of(b));
  EXPECT_EQ(a.files.at("profiles.csv"), b.files.at("profiles.csv"));
  EXPECT_GT(a.result.grains_initial(), 100U);
  EXPECT_GT(a.result.steps(), 1000U);
}

TEST_P(Run, ResumeFromAnyCheckpointGivesTheUninterruptedResult) {
  const proto::JobSpec spec = short_spec(GetParam());
  std::vector<std::string> checkpoints;
  Hooks hooks;
  hooks.checkpoint = [&](std::string&& bytes) { checkpoints.push_back(std::move(bytes)); };
  hooks.checkpoint_every = std::chrono::duration<double>(1e-9);  // at every poll
  const Output full = run(spec, hooks, {});
  ASSERT_GT(checkpoints.size(), 10U);
  for (std::size_t k : {std::size_t{1}, checkpoints.size() / 2, checkpoints.size() - 1}) {
    RunOptions resume;
    resume.resume = &checkpoints[k];
    const Output resumed = run(spec, {}, resume);
    SCOPED_TRACE(k);
    EXPECT_EQ(resumed.result.state_hash(), full.result.state_hash());
    EXPECT_EQ(fits_of(resumed), fits_of(full));
    EXPECT_EQ(resumed.files.at("measurements.csv"), full.files.at("measurements.csv"));
  }
  // A checkpoint of another spec is refused (test_checkpoint_refusal.cpp: the job starts over).
  proto::JobSpec other = spec;
  other.set_seed(spec.seed() + 1);
  EXPECT_THROW(check_checkpoint(checkpoints[1], other), CheckpointRefused);
}

TEST_P(Run, InterruptHandsOutACheckpointThatResumes) {
  const proto::JobSpec spec = short_spec(GetParam());
  const Output full = run(spec, {}, {});
  std::string last;
  int polls = 0;
  Hooks hooks;
  hooks.checkpoint = [&](std::string&& bytes) { last = std::move(bytes); };
  hooks.checkpoint_every = std::chrono::hours(1);
  hooks.interrupted = [&] { return ++polls > 40; };
  EXPECT_THROW(run(spec, hooks, {}), Interrupted);
  ASSERT_FALSE(last.empty());
  RunOptions resume;
  resume.resume = &last;
  EXPECT_EQ(run(spec, {}, resume).result.state_hash(), full.result.state_hash());
}

TEST_P(Run, CancelStopsTheRun) {
  Hooks hooks;
  int polls = 0;
  hooks.cancelled = [&] { return ++polls > 5; };
  EXPECT_THROW(run(short_spec(GetParam()), hooks, {}), Cancelled);
}

TEST_P(Run, ContinuumModelRunsThroughTheSameAnalysis) {
  proto::JobSpec spec = preset(GetParam() == 2 ? "paper-2d" : "paper-3d");
  apply_assignment(spec, "model=ndt");
  apply_assignment(spec, "ndt_c=0.05");
  apply_assignment(spec, "ndt_mu=0.45");
  apply_assignment(spec, "ndt_initial_slope=0.42");
  const Output out = run(spec, {}, {});
  // A transport law fitted to the continuum model's own profiles gives back its c and mu.
  const auto& fits = out.summary.at("fits");
  ASSERT_TRUE(fits.at("c").is_number()) << out.summary.dump();
  EXPECT_NEAR(fits.at("c").get<double>(), 0.05, 0.005);
  EXPECT_NEAR(fits.at("mu").get<double>(), 0.45, 0.02);
}

INSTANTIATE_TEST_SUITE_P(Dimensions, Run, ::testing::Values(2, 3),
                         [](const auto& info) { return std::to_string(info.param) + "D"; });

TEST(Scene, WritesTrajectoryAndEnergyFromTimeZero) {
  const auto scene = nlohmann::json::parse(R"({"dimension": 3,
    "contact": {"k_n": 1e4, "kt_over_kn": 0.2857142857, "mu_m": 0.8, "restitution": 0.8},
    "gravity": 1.0, "dt_fraction": 50, "duration": 2.0, "output_interval": 0.01,
    "floor": {"amplitude": 0.0, "frequency": 0.0, "ramp": 0.0},
    "grains": [{"x": [0, 0, 1.5], "v": [0, 0, -1], "w": [0, 0, 0], "d": 1.0},
               {"x": [0, 0, 0], "d": 1.0, "floor": true}]})");
  const dem::SceneOutput out = dem::run_scene(scene, 1);
  EXPECT_EQ(out.trajectory_csv.substr(0, out.trajectory_csv.find('\n')), "t,id,x,y,z,vx,vy,vz,wx,wy,wz");
  // 201 samples of 2 grains plus the header.
  EXPECT_EQ(std::count(out.trajectory_csv.begin(), out.trajectory_csv.end(), '\n'), 1 + 201 * 2);
  EXPECT_EQ(out.trajectory_csv.substr(out.trajectory_csv.find('\n') + 1, 4), "0,0,");
  // Free fall before the first touch: z(t) = 1.5 - t - t^2/2 at t = 0.3 (sample 30).
  std::istringstream rows(out.trajectory_csv);
  std::string line;
  for (int k = 0; k <= 2 * 30 + 1; ++k) std::getline(rows, line);
  double t, id, x, y, z;
  char comma;
  std::istringstream(line) >> t >> comma >> id >> comma >> x >> comma >> y >> comma >> z;
  EXPECT_NEAR(t, 0.3, 1e-3);
  EXPECT_NEAR(z, 1.5 - t - 0.5 * t * t, 1e-9);
  auto bad = scene;
  bad["dt_fraction"] = 5;
  EXPECT_THROW(dem::run_scene(bad, 1), std::invalid_argument);
  bad = scene;
  bad["grains"][0]["x"] = "up";
  try {
    dem::run_scene(bad, 1);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("grains[0].x"), std::string::npos);
  }
}

}  // namespace
}  // namespace pileflow::job

namespace pileflow::job {
namespace {

TEST(MassBalance, ProfileVolumeAndRemovalsAreReported) {
  proto::JobSpec spec = preset("small-2d");
  spec.set_duration_s(0.3);
  const Output out = run(spec, {}, {});
  const auto& m = out.summary.at("mass_balance");
  // Removed grains are counted with their volume (SPEC §6): the run removed some, and the
  // balance's removals during the run cannot exceed the total.
  ASSERT_GT(out.result.grains_removed(), 0U);
  EXPECT_GT(m.at("removed_volume_during_run").get<double>(), 0.0);
  EXPECT_LE(m.at("removed_volume_during_run").get<double>(), out.summary.at("removed_volume").get<double>() + 1e-9);
  // The settled pile of disks fills less than the 2D close packing 0.91 of the volume
  // under its surface, and more than half of it (random loose packing of disks is ~0.77;
  // the surface bins add some empty volume).
  EXPECT_GT(m.at("packing_fraction_start").get<double>(), 0.5);
  EXPECT_LT(m.at("packing_fraction_start").get<double>(), 0.91);
}

}  // namespace
}  // namespace pileflow::job
