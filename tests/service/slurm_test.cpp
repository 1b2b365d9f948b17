// pileflowd --executor slurm on a real one-node Slurm cluster (scripts/slurm-local; the
// test script starts it). Jobs go through sbatch, their state_hashes equal in-process
// runs; a scancel from outside requeues a job and it resumes from its checkpoint; a
// pileflow cancel cancels the Slurm job; kill -9 of the daemon loses nothing. Skipped,
// with the reason, where no Slurm controller answers.
#include <cstdlib>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

#include "tests/service/harness.h"

namespace pileflow::testing {
namespace {

// A shell command's output (Slurm's tools are looked up on the PATH).
CommandResult shell(const std::string& command) { return run_program("/bin/sh", {"-c", command}); }

class Slurm : public ::testing::Test {
 protected:
  void SetUp() override {
    // The local cluster of this checkout when SLURM_CONF does not name another.
    const std::filesystem::path local = std::filesystem::path(PILEFLOW_SOURCE_DIR) / "var/slurm/slurm.conf";
    if (std::getenv("SLURM_CONF") == nullptr && std::filesystem::exists(local)) {
      ::setenv("SLURM_CONF", local.c_str(), 1);
    }
    const auto ping = shell("scontrol ping 2>&1");
    if (ping.exit_code != 0 || ping.out.find("is UP") == std::string::npos) {
      GTEST_SKIP() << "no Slurm controller answers (`scontrol ping`: " << ping.out
                   << "); `scripts/slurm-local start` brings up a one-node cluster";
    }
  }

  // Slurm's own record of a job, `scontrol show job -o`, once the job has ended (a worker
  // that handed in its result may take a moment to exit).
  static std::string slurm_record(const std::string& slurm_job_id) {
    std::string record;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    while (std::chrono::steady_clock::now() < deadline) {
      record = shell("scontrol show job -o " + slurm_job_id + " 2>&1").out;
      const bool alive = record.find("JobState=RUNNING") != std::string::npos ||
                         record.find("JobState=COMPLETING") != std::string::npos ||
                         record.find("JobState=PENDING") != std::string::npos;
      if (!alive) return record;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return record;
  }

  static std::string local_state_hash(const std::vector<std::string>& sets) {
    std::vector<std::string> args = {"run", "--preset", "small-2d", "--json"};
    for (const auto& set : sets) args.insert(args.end(), {"--set", set});
    const auto run = run_program(build_path("pileflow"), args);
    EXPECT_EQ(run.exit_code, 0) << run.err;
    return run.json()["state_hash"].get<std::string>();
  }

  static nlohmann::json wait_for_worker(const Daemon& daemon, std::int64_t id) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    nlohmann::json job;
    while (std::chrono::steady_clock::now() < deadline) {
      job = daemon.client_json({"show", std::to_string(id)});
      if (!job.value("worker", "").empty() && !job.value("node", "").empty()) return job;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    ADD_FAILURE() << "no worker took job " << id << ": " << job.dump();
    return job;
  }

  // Long enough that a kill sent after the first checkpoint lands before the job ends, even
  // when the daemon, at nice 19 by default, is slow to record that checkpoint on a loaded
  // machine: a 1.5 s job (about 2 s of CPU) sometimes ended first.
  const std::vector<std::string> kResumable = {"duration_s=5", "checkpoint_every_s=0.3"};
};

TEST_F(Slurm, ASweepRunsThroughSbatchAndMatchesInProcessRuns) {
  TempDir dir;
  Daemon daemon(dir, {"--executor", "slurm", "--threads-per-job", "1", "--slurm-max-jobs", "4", "--slurm-partition",
                      "debug", "--slurm-extra", "--comment=pileflow-test --nice=0"});
  const auto sweep =
      daemon.client_json({"sweep", "--preset", "small-2d", "--set", "duration_s=0.2", "--set", "seed=11,12,13,14"});
  ASSERT_EQ(sweep["count"], 4);
  for (const auto& id_json : sweep["ids"]) {
    const std::int64_t id = id_json.get<std::int64_t>();
    const auto job = wait_for_job(daemon, id, std::chrono::seconds(300));
    ASSERT_EQ(job["state"], "succeeded") << job.dump();
    const std::string slurm_id = job.value("slurm_job_id", "");
    ASSERT_FALSE(slurm_id.empty()) << job.dump();
    EXPECT_FALSE(job.value("node", "").empty()) << job.dump();
    // Slurm's own record: our batch job, one CPU per task (the daemon's threads), completed.
    const auto record = slurm_record(slurm_id);
    EXPECT_NE(record.find("JobName=pileflow-" + std::to_string(id)), std::string::npos) << record;
    EXPECT_NE(record.find("JobState=COMPLETED"), std::string::npos) << record;
    EXPECT_NE(record.find("CPUs/Task=1"), std::string::npos) << record;
    EXPECT_NE(record.find("Partition=debug"), std::string::npos) << record;        // --slurm-partition
    EXPECT_NE(record.find("Comment=pileflow-test"), std::string::npos) << record;  // --slurm-extra
    EXPECT_EQ(job["state_hash"],
              local_state_hash({"duration_s=0.2", "seed=" + job["spec"]["seed"].get<std::string>()}));
  }
  EXPECT_EQ(integrity_check(daemon.database()), "ok");
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST_F(Slurm, AScancelFromOutsideRequeuesAndAPileflowCancelScancels) {
  const std::string reference = local_state_hash(kResumable);
  TempDir dir;
  Daemon daemon(dir, {"--executor", "slurm"});
  const std::int64_t id = daemon.client_json(
      {"submit", "--preset", "small-2d", "--set", kResumable[0], "--set", kResumable[1]})["id"];
  wait_for_event(daemon, id, "checkpoint", "received");
  const std::string first_slurm_id = daemon.client_json({"show", std::to_string(id)})["slurm_job_id"];
  const auto scancel = shell("scancel " + first_slurm_id + " 2>&1");
  ASSERT_EQ(scancel.exit_code, 0) << scancel.out;
  // The requeue, not the submit's own "queued by": the worker, stopped by SIGTERM, hands
  // in a checkpoint ("...; resumes from its checkpoint"), or, if Slurm killed it first, the
  // daemon sees the Slurm job gone ("...; resumes from the last checkpoint received").
  wait_for_event(daemon, id, "state", "; resumes from ", std::chrono::seconds(120));
  const auto done = wait_for_job(daemon, id, std::chrono::seconds(300));
  EXPECT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["state_hash"], reference);
  EXPECT_GE(done["attempts"].get<int>(), 2);
  EXPECT_NE(done["slurm_job_id"], first_slurm_id);
  EXPECT_NE(slurm_record(first_slurm_id).find("JobState=CANCELLED"), std::string::npos);
  wait_for_event(daemon, id, "resumed", "checkpoint", std::chrono::seconds(5));

  // pileflow cancel stops the Slurm job.
  const std::int64_t long_id =
      daemon.client_json({"submit", "--preset", "small-2d", "--set", "duration_s=30", "--set", "seed=5"})["id"];
  const auto running = wait_for_worker(daemon, long_id);
  const std::string slurm_id = running["slurm_job_id"];
  const auto cancelled = daemon.client({"cancel", std::to_string(long_id)});
  EXPECT_EQ(cancelled.exit_code, 0) << cancelled.err;
  const auto stopped = wait_for_job(daemon, long_id, std::chrono::seconds(120));
  EXPECT_EQ(stopped["state"], "cancelled") << stopped.dump();
  EXPECT_NE(slurm_record(slurm_id).find("JobState=CANCELLED"), std::string::npos) << slurm_record(slurm_id);
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST_F(Slurm, AWorkerKilledOnItsNodeIsRequeuedFromSlurmsRecord) {
  const std::string reference = local_state_hash(kResumable);
  TempDir dir;
  Daemon daemon(dir, {"--executor", "slurm"});
  const std::int64_t id = daemon.client_json(
      {"submit", "--preset", "small-2d", "--set", kResumable[0], "--set", kResumable[1]})["id"];
  wait_for_event(daemon, id, "checkpoint", "received");
  const std::string first_slurm_id = daemon.client_json({"show", std::to_string(id)})["slurm_job_id"];
  // SIGKILL to the batch job: the worker dies without a word, as on a crashed node; only
  // Slurm's record (squeue/scontrol) tells the daemon.
  const auto killed = shell("scancel --batch --signal=KILL " + first_slurm_id + " 2>&1");
  ASSERT_EQ(killed.exit_code, 0) << killed.out;
  wait_for_event(daemon, id, "state", "Slurm job " + first_slurm_id + " ended", std::chrono::seconds(120));
  const auto done = wait_for_job(daemon, id, std::chrono::seconds(300));
  EXPECT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["state_hash"], reference);
  EXPECT_GE(done["attempts"].get<int>(), 2);
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST_F(Slurm, ANodeWithoutTheWorkerFailsTheJobAfterThreeStarts) {
  TempDir dir;
  Daemon daemon(dir, {"--executor", "slurm", "--slurm-worker", (dir / "no-such-pileflow").string()});
  const std::int64_t id =
      daemon.client_json({"submit", "--preset", "small-2d", "--set", "duration_s=0.2"})["id"];
  const auto job = wait_for_job(daemon, id, std::chrono::seconds(180));
  EXPECT_EQ(job["state"], "failed") << job.dump();
  EXPECT_EQ(job["attempts"], 3) << job.dump();  // requeued twice, then given up (kMostUnreachedStarts)
  const std::string error = job["error"];
  EXPECT_NE(error.find("before a worker reached the daemon"), std::string::npos) << error;
  EXPECT_NE(error.find(".out"), std::string::npos) << error;  // names the batch output to read
  EXPECT_EQ(daemon.terminate(), 0);
}

TEST_F(Slurm, Kill9OfTheDaemonWhileSlurmJobsRunLosesNothing) {
  const std::string reference = local_state_hash(kResumable);
  TempDir dir;
  Daemon daemon(dir, {"--executor", "slurm"});
  const std::int64_t id = daemon.client_json(
      {"submit", "--preset", "small-2d", "--set", kResumable[0], "--set", kResumable[1]})["id"];
  wait_for_event(daemon, id, "checkpoint", "received");
  daemon.kill9();
  EXPECT_EQ(integrity_check(daemon.database()), "ok");
  daemon.restart();
  const auto done = wait_for_job(daemon, id, std::chrono::seconds(300));
  EXPECT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["state_hash"], reference);
  EXPECT_GE(done["attempts"].get<int>(), 2);
  EXPECT_EQ(integrity_check(daemon.database()), "ok");
  EXPECT_EQ(daemon.terminate(), 0);
}

}  // namespace
}  // namespace pileflow::testing
