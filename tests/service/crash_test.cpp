// A job survives its daemon: after kill -9 and after SIGTERM it resumes from its last
// checkpoint and ends with the state_hash and fits of an uninterrupted run.
#include <thread>

#include <gtest/gtest.h>

#include "tests/service/harness.h"

namespace pileflow::testing {
namespace {

// Long enough that the job is still running when the daemon is stopped after a
// checkpoint: the event is polled every 100 ms, and a whole job of 0.8 s took 0.64 s of
// wall time here, so it could end before the stop came.
const std::vector<std::string> kSpec = {"--preset", "small-2d", "--set", "duration_s=5", "--set",
                                        "checkpoint_every_s=0.3"};

std::vector<std::string> submit_args(bool force) {
  std::vector<std::string> args = {"submit"};
  args.insert(args.end(), kSpec.begin(), kSpec.end());
  if (force) args.push_back("--force");
  return args;
}

void expect_same_result(const nlohmann::json& resumed, const nlohmann::json& reference) {
  EXPECT_EQ(resumed["state"], "succeeded") << resumed.dump();
  EXPECT_EQ(resumed["state_hash"], reference["state_hash"]);
  EXPECT_EQ(resumed["fits"], reference["fits"]);
  EXPECT_EQ(resumed["repose_slope"], reference["repose_slope"]);
  EXPECT_EQ(resumed["grains_removed"], reference["grains_removed"]);
  EXPECT_GE(resumed["attempts"].get<int>(), 2);
}

bool has_event(const Daemon& daemon, std::int64_t id, const std::string& kind) {
  for (const auto& e : daemon.client_json({"events", std::to_string(id)})) {
    if (e["kind"] == kind) return true;
  }
  return false;
}

TEST(Service, JobResumesAfterKill9AndAfterSigterm) {
  TempDir dir;
  Daemon daemon(dir, {"--workers", "1"});
  const std::int64_t reference_id = daemon.client_json(submit_args(false))["id"];
  const auto reference = wait_for_job(daemon, reference_id);
  ASSERT_EQ(reference["state"], "succeeded") << reference.dump();

  // kill -9 after a checkpoint was written mid-run.
  const std::int64_t crashed_id = daemon.client_json(submit_args(true))["id"];
  ASSERT_NE(crashed_id, reference_id);
  wait_for_event(daemon, crashed_id, "checkpoint", "saved");
  daemon.kill9();
  EXPECT_EQ(integrity_check(daemon.database()), "ok");
  daemon.restart();
  const auto crashed = wait_for_job(daemon, crashed_id);
  expect_same_result(crashed, reference);
  EXPECT_TRUE(has_event(daemon, crashed_id, "resumed"));

  // SIGTERM: the daemon checkpoints, requeues the job and exits 0.
  const std::int64_t stopped_id = daemon.client_json(submit_args(true))["id"];
  wait_for_event(daemon, stopped_id, "state", "running");
  wait_for_event(daemon, stopped_id, "checkpoint", "saved");
  EXPECT_EQ(daemon.terminate(), 0);
  EXPECT_EQ(integrity_check(daemon.database()), "ok");
  daemon.restart();
  const auto events = daemon.client_json({"events", std::to_string(stopped_id)});
  bool requeued = false;
  for (const auto& e : events) {
    if (e["message"].get<std::string>().find("interrupted by the daemon shutting down") != std::string::npos) requeued = true;
  }
  EXPECT_TRUE(requeued) << events.dump();
  const auto stopped = wait_for_job(daemon, stopped_id);
  expect_same_result(stopped, reference);
  EXPECT_TRUE(has_event(daemon, stopped_id, "resumed"));
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST(Service, ClientRidesOutADaemonRestart) {
  TempDir dir;
  Daemon daemon(dir);
  const std::int64_t id = daemon.client_json({"submit", "--preset", "small-2d", "--set", "duration_s=0.5", "--set",
                                              "checkpoint_every_s=0.3"})["id"];
  wait_for_event(daemon, id, "checkpoint", "saved");
  // watch polls through the crash: its requests time out, it reopens its socket and
  // asks again until the restarted daemon answers.
  Background watch(build_path("pileflow"), {"watch", std::to_string(id), "--timeout", "1", "--retries", "10"},
                   {{"PILEFLOW_ENDPOINT", daemon.endpoint()}});
  std::this_thread::sleep_for(300ms);
  daemon.kill9();
  std::this_thread::sleep_for(1500ms);
  daemon.restart();
  const auto watched = watch.finish();
  EXPECT_EQ(watched.exit_code, 0) << watched.err;
  EXPECT_NE(watched.out.find("100.0% succeeded"), std::string::npos) << watched.out;
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST(Service, FailedJobKeepsTheDaemonServing) {
  TempDir dir;
  Daemon daemon(dir);
  // Shaken far too hard (10 mm at 20 kHz) a tiny pile blows up; the core's message names
  // the step, the grain and the quantity.
  const std::int64_t blown = daemon.client_json({"submit", "--preset", "small-2d", "--set", "amplitude_mm=10", "--set",
                                                 "frequency_hz=20000", "--set", "ramp_s=0.001", "--set",
                                                 "disk_radius_mm=3", "--set", "slope_half_window_mm=1"})["id"];
  const auto blew_up = wait_for_job(daemon, blown, std::chrono::seconds(120));
  EXPECT_EQ(blew_up["state"], "failed");
  EXPECT_NE(blew_up["error"].get<std::string>().find("blew up"), std::string::npos) << blew_up["error"];
  EXPECT_EQ(daemon.client({"wait", std::to_string(blown)}).exit_code, 3);

  // ndt_initial = job:<id> needs that job's stored profile; a job that does not exist
  // fails inside the run, with its message, and the daemon carries on.
  const std::int64_t id = daemon.client_json({"submit", "--preset", "small-2d", "--set", "model=ndt", "--set", "ndt_c=0.1",
                                              "--set", "ndt_mu=0.5", "--set", "ndt_initial=job:999"})["id"];
  const auto failed = wait_for_job(daemon, id, std::chrono::seconds(120));
  EXPECT_EQ(failed["state"], "failed");
  EXPECT_FALSE(failed["error"].get<std::string>().empty());
  EXPECT_TRUE(has_event(daemon, id, "failure"));
  EXPECT_EQ(daemon.client({"ping"}).exit_code, 0);
  EXPECT_EQ(daemon.client({"export", std::to_string(id)}).exit_code, 5);  // refused: the job failed
  EXPECT_EQ(daemon.terminate(), 0);
}

}  // namespace
}  // namespace pileflow::testing
