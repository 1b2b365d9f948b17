// Storage faults: an error injected at the Nth write of SQLite (tests/service/fault_vfs.h),
// for every N through a job's result transaction and through a submit, as I/O errors and as
// a full disk (SQLITE_FULL from that write on). The store stays intact, the same Store keeps
// serving, and the job either has its whole result or none (then it fails with SQLite's
// message, as the worker records it). A full disk under the checkpoint file: a warning event,
// the job goes on and ends with the uninterrupted state_hash.
#include <unistd.h>

#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>

#include "core/job/run.h"
#include "core/job/spec.h"
#include "server/sqlite.h"
#include "server/store.h"
#include "tests/service/fault_vfs.h"
#include "tests/service/harness.h"

namespace pileflow::server {
namespace {

using pileflow::testing::FaultVfs;
using pileflow::testing::TempDir;
using pileflow::testing::tiny_spec;


std::int64_t scalar(const std::filesystem::path& path, const std::string& sql) {
  Database db(path.string());
  auto statement = db.prepare(sql);
  statement.step();
  return statement.column_int(0);
}

// A store with one running job, closed (its WAL folded into the file), to copy per N.
std::filesystem::path running_job_store(const TempDir& dir, std::int64_t& id) {
  const auto path = dir / "base.sqlite";
  Store store(path);
  id = store.submit({tiny_spec()}, "alice", false).at(0).id;
  EXPECT_TRUE(store.start(id));
  return path;
}

std::filesystem::path copy_of(const std::filesystem::path& base, const TempDir& dir, const std::string& name) {
  const auto path = dir / name;
  std::filesystem::copy_file(base, path, std::filesystem::copy_options::overwrite_existing);
  return path;
}

struct Sweep {
  int error;
  bool sticky;
  const char* sqlite_message;  // sqlite3_errstr of the error
};

class ResultWriteFaults : public ::testing::TestWithParam<Sweep> {};

TEST_P(ResultWriteFaults, EveryWriteOfTheResultTransaction) {
  const Sweep sweep = GetParam();
  FaultVfs& vfs = FaultVfs::instance();
  vfs.install();
  TempDir dir;
  std::int64_t id = 0;
  const auto base = running_job_store(dir, id);
  const job::Output output = job::run(tiny_spec(), {}, {});
  std::size_t expected_fits = 0;
  for (const auto& f : output.result.fits()) expected_fits += static_cast<std::size_t>(f.parameters_size());

  long n = 1, failed_runs = 0;
  for (;; ++n) {
    const auto path = copy_of(base, dir, "n" + std::to_string(n) + ".sqlite");
    bool stored = false;
    long failures = 0;
    {
      Store store(path);
      vfs.arm(n, sweep.error, sweep.sticky);
      std::string message;
      try {
        store.finish_succeeded(id, output);
        stored = true;
      } catch (const StoreError& e) {
        message = e.what();
      }
      failures = vfs.failures();
      vfs.disarm();
      if (failures == 0) {
        EXPECT_TRUE(stored);
        break;  // N is past the transaction's last write
      }
      SCOPED_TRACE("write " + std::to_string(n));
      if (!stored) {
        ++failed_runs;
        EXPECT_NE(message.find(sweep.sqlite_message), std::string::npos) << message;
        // The worker records the failure with SQLite's message; the store serves on.
        store.finish_failed(id, message);
        EXPECT_EQ(store.job(id, false)->state(), "failed");
        EXPECT_NE(store.job(id, false)->error().find(sweep.sqlite_message), std::string::npos);
      }
      EXPECT_FALSE(store.submit({tiny_spec()}, "bob", true).empty());
      EXPECT_EQ(store.integrity_check(), "ok");
    }
    // Reopened (as after a restart): intact, and the result is whole or absent.
    SCOPED_TRACE("write " + std::to_string(n) + " reopened");
    EXPECT_EQ(Store(path).integrity_check(), "ok");
    const auto results = scalar(path, "SELECT count(*) FROM results WHERE job_id = " + std::to_string(id));
    const auto fits = scalar(path, "SELECT count(*) FROM fits WHERE job_id = " + std::to_string(id));
    const auto files = scalar(path, "SELECT count(*) FROM result_files WHERE job_id = " + std::to_string(id));
    if (stored) {
      EXPECT_EQ(results, 1);
      EXPECT_EQ(static_cast<std::size_t>(fits), expected_fits);
      EXPECT_EQ(static_cast<std::size_t>(files), output.files.size());
    } else {
      EXPECT_EQ(results + fits + files, 0) << "a partial result was stored";
    }
    std::filesystem::remove(path);
  }
  EXPECT_GT(n, 2) << "the result transaction made fewer than two writes";
  EXPECT_GT(failed_runs, 0);
  std::printf("%s: %ld writes in the result transaction, each failed in turn: %ld runs refused the result whole, "
              "store intact after every one\n",
              sweep.sqlite_message, n - 1, failed_runs);
}

INSTANTIATE_TEST_SUITE_P(Errors, ResultWriteFaults,
                         ::testing::Values(Sweep{SQLITE_IOERR_WRITE, false, "disk I/O error"},
                                           Sweep{SQLITE_FULL, true, "database or disk is full"}));

TEST(SubmitWriteFaults, EveryWriteOfASubmitWithARequestId) {
  FaultVfs& vfs = FaultVfs::instance();
  vfs.install();
  TempDir dir;
  const auto base = dir / "base.sqlite";
  { Store store(base); }
  long n = 1;
  for (;; ++n) {
    const auto path = copy_of(base, dir, "n" + std::to_string(n) + ".sqlite");
    Store store(path);
    vfs.arm(n, SQLITE_FULL, true);
    bool queued = false;
    try {
      queued = !store.submit({tiny_spec(), job::preset("small-3d")}, "alice", true, "req-1").empty();
    } catch (const StoreError& e) {
      EXPECT_NE(std::string(e.what()).find("database or disk is full"), std::string::npos) << e.what();
    }
    const long failures = vfs.failures();
    vfs.disarm();
    SCOPED_TRACE("write " + std::to_string(n));
    if (failures == 0) {
      EXPECT_TRUE(queued);
      break;
    }
    EXPECT_FALSE(queued);
    EXPECT_EQ(store.integrity_check(), "ok");
    // Nothing of the failed submit stayed; its retry queues both jobs, once.
    EXPECT_EQ(scalar(path, "SELECT count(*) FROM jobs"), 0);
    const auto retried = store.submit({tiny_spec(), job::preset("small-3d")}, "alice", true, "req-1");
    EXPECT_EQ(retried.size(), 2U);
    EXPECT_EQ(store.submit({tiny_spec(), job::preset("small-3d")}, "alice", true, "req-1")[0].id, retried[0].id);
    EXPECT_EQ(scalar(path, "SELECT count(*) FROM jobs"), 2);
  }
  EXPECT_GT(n, 2);
  std::printf("submit: %ld writes, each failed in turn (SQLITE_FULL): nothing stored, the retry queued once\n", n - 1);
}

// A full disk under the checkpoint file (its temporary file is /dev/full): every checkpoint
// fails with ENOSPC, a warning event says so, and the job still succeeds with the state_hash
// of an uninterrupted run; the daemon keeps serving.
TEST(StorageFaults, FullDiskDuringACheckpointWarnsAndTheJobCompletes) {
  TempDir dir;
  pileflow::testing::Daemon daemon(dir, {"--workers", "1"});
  const auto folder = daemon.database().string() + ".checkpoints";
  std::filesystem::create_directories(folder);
  std::filesystem::create_symlink("/dev/full", folder + "/job-1.checkpoint.tmp");
  const std::int64_t id = daemon.client_json({"submit", "--preset", "small-2d", "--set", "duration_s=0.3", "--set",
                                              "checkpoint_every_s=0.1"})["id"];
  ASSERT_EQ(id, 1);
  const auto job = pileflow::testing::wait_for_job(daemon, id);
  EXPECT_EQ(job["state"], "succeeded") << job.dump();
  bool warned = false;
  for (const auto& e : daemon.client_json({"events", "1"})) {
    const std::string message = e["message"];
    if (e["kind"] == "warning" && message.find("checkpoint not written") != std::string::npos &&
        message.find("No space left on device") != std::string::npos) {
      warned = true;
    }
  }
  EXPECT_TRUE(warned);
  auto spec = job::preset("small-2d");
  spec.set_duration_s(0.3);
  EXPECT_EQ(job["state_hash"], job::run(spec, {}, {}).result.state_hash());
  EXPECT_EQ(daemon.client_json({"ping"})["user"], "tester");
  EXPECT_EQ(daemon.terminate(), 0);
  EXPECT_EQ(pileflow::testing::integrity_check(daemon.database()), "ok");
}

}  // namespace
}  // namespace pileflow::server
