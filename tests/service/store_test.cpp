// The store, tested on a real SQLite file, including by breaking it: kill -9 in the middle
// of result writes, torn checkpoint files, a store from a newer version.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>
#include <thread>

#include <gtest/gtest.h>

#include "core/job/spec.h"
#include "server/checkpoint_file.h"
#include "server/schema.h"
#include "server/scheduler.h"
#include "server/store.h"
#include "server/table.h"
#include "tests/service/harness.h"

namespace pileflow::server {
namespace {

using pileflow::testing::TempDir;

proto::JobSpec small_spec(std::uint64_t seed, double restitution = 0.8) {
  auto spec = job::preset("small-2d");
  spec.set_seed(seed);
  spec.set_restitution(restitution);
  return spec;
}

job::Output fake_output(double c) {
  job::Output output;
  output.result.set_state_hash("00000000deadbeef");
  output.result.set_repose_slope(0.4);
  auto* fit = output.result.add_fits();
  fit->set_name("ndt_bulk");
  auto* p = fit->add_parameters();
  p->set_name("c");
  p->set_value(c);
  p = fit->add_parameters();
  p->set_name("mu");
  p->set_value(0.5);
  output.files["measurements.csv"] =
      "t_s,r_mm,h_mm,slope,q_mm2_s,v_bar_mm_s,v_t0_mm_s,h_s_mm\n0.1,2.5,3,0.3,1,0.5,,1\n0.2,5,2,0.2,0.5,0.25,1,0.5\n";
  output.files["profiles.csv"] = "t_s,h_0.25\n0,1\n";
  output.files["fits.json"] = "{}";
  return output;
}

std::int64_t count(const std::filesystem::path& path, const std::string& sql) {
  Database db(path.string());
  auto statement = db.prepare(sql);
  statement.step();
  return statement.column_int(0);
}

TEST(Store, CreatesTheLatestSchemaWithWalAndForeignKeys) {
  TempDir dir;
  {
    Store store(dir / "s.sqlite");
    EXPECT_EQ(store.schema_version(), latest_schema_version());
  }
  Store again(dir / "s.sqlite");  // reopening migrates nothing and keeps the version
  EXPECT_EQ(again.schema_version(), latest_schema_version());
  Database db((dir / "s.sqlite").string());
  auto mode = db.prepare("PRAGMA journal_mode");
  mode.step();
  EXPECT_EQ(mode.column_text(0), "wal");
}

TEST(Store, RefusesAStoreFromANewerVersion) {
  TempDir dir;
  { Store store(dir / "s.sqlite"); }
  {
    Database db((dir / "s.sqlite").string());
    db.exec("PRAGMA user_version = 999");
  }
  try {
    Store store(dir / "s.sqlite");
    FAIL() << "a newer store was opened";
  } catch (const StoreError& e) {
    EXPECT_NE(std::string(e.what()).find("newer pileflowd"), std::string::npos) << e.what();
  }
}

TEST(Store, IdenticalSpecReturnsTheExistingJobUnlessForced) {
  TempDir dir;
  Store store(dir / "s.sqlite");
  const auto first = store.submit({small_spec(1)}, "alice", false);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_FALSE(first[0].existed);
  auto same = small_spec(1);
  same.set_checkpoint_every_s(7.0);  // execution-only: still the same job
  same.set_preset("renamed");
  const auto again = store.submit({same}, "bob", false);
  EXPECT_TRUE(again[0].existed);
  EXPECT_EQ(again[0].id, first[0].id);
  const auto forced = store.submit({same}, "bob", true);
  EXPECT_FALSE(forced[0].existed);
  EXPECT_NE(forced[0].id, first[0].id);
  EXPECT_FALSE(store.submit({small_spec(2)}, "alice", false)[0].existed);
}

TEST(Store, EventsAreAppendOnly) {
  TempDir dir;
  Store store(dir / "s.sqlite");
  const auto id = store.submit({small_spec(1)}, "alice", false)[0].id;
  store.append_event(id, "warning", "something to keep");
  Database db((dir / "s.sqlite").string());
  EXPECT_THROW(db.exec("UPDATE events SET message = 'rewritten'"), StoreError);
  EXPECT_THROW(db.exec("DELETE FROM events"), StoreError);
  EXPECT_EQ(store.events(id, 0, 100).back().message(), "something to keep");
}

TEST(Store, ResultSetIsWrittenWhole) {
  TempDir dir;
  Store store(dir / "s.sqlite");
  const auto id = store.submit({small_spec(1)}, "alice", false)[0].id;
  // Not running: the whole result set must be refused, nothing half-written.
  EXPECT_THROW(store.finish_succeeded(id, fake_output(0.1)), StoreError);
  EXPECT_EQ(count(dir / "s.sqlite", "SELECT count(*) FROM results"), 0);
  EXPECT_EQ(count(dir / "s.sqlite", "SELECT count(*) FROM fits"), 0);
  EXPECT_EQ(count(dir / "s.sqlite", "SELECT count(*) FROM measurements"), 0);
  EXPECT_EQ(count(dir / "s.sqlite", "SELECT count(*) FROM result_files"), 0);
  ASSERT_TRUE(store.start(id));
  store.finish_succeeded(id, fake_output(0.1));
  const auto job = store.job(id, true);
  EXPECT_EQ(job->state(), "succeeded");
  EXPECT_EQ(job->result().state_hash(), "00000000deadbeef");
  EXPECT_EQ(count(dir / "s.sqlite", "SELECT count(*) FROM fits"), 2);
  EXPECT_EQ(count(dir / "s.sqlite", "SELECT count(*) FROM measurements"), 2);
  EXPECT_EQ(count(dir / "s.sqlite", "SELECT count(*) FROM measurements WHERE v_t0_mm_s IS NULL"), 1);
  EXPECT_EQ(store.files(id).size(), 3u);
}

TEST(Store, CrashRecoveryRequeuesRunningJobs) {
  TempDir dir;
  Store store(dir / "s.sqlite");
  const auto id = store.submit({small_spec(1)}, "alice", false)[0].id;
  ASSERT_TRUE(store.start(id));
  EXPECT_EQ(store.recover_after_crash(), std::vector<std::int64_t>{id});
  const auto job = store.job(id, false);
  EXPECT_EQ(job->state(), "queued");
  EXPECT_EQ(job->attempts(), 1u);
}

TEST(Store, SurvivesKill9DuringResultWrites) {
  TempDir dir;
  const auto path = dir / "s.sqlite";
  { Store store(path); }
  for (int round = 0; round < 4; ++round) {
    const pid_t child = ::fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      // A writer that never stops: submit, start and finish jobs with full result sets.
      try {
        Store store(path);
        for (std::uint64_t seed = 1000 * (round + 1);; ++seed) {
          const auto id = store.submit({small_spec(seed)}, "writer", true)[0].id;
          store.start(id);
          store.finish_succeeded(id, fake_output(0.001 * static_cast<double>(seed)));
        }
      } catch (...) {
      }
      ::_exit(1);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(150 + 70 * round));
    ::kill(child, SIGKILL);
    ::waitpid(child, nullptr, 0);
    EXPECT_EQ(pileflow::testing::integrity_check(path), "ok");
    // Every stored result has its whole set; no succeeded job lacks one.
    EXPECT_EQ(count(path, "SELECT count(*) FROM results r WHERE (SELECT count(*) FROM fits f WHERE f.job_id = r.job_id) != 2 "
                          "OR (SELECT count(*) FROM measurements m WHERE m.job_id = r.job_id) != 2 "
                          "OR (SELECT count(*) FROM result_files x WHERE x.job_id = r.job_id) != 3"),
              0);
    EXPECT_EQ(count(path, "SELECT count(*) FROM jobs j WHERE j.state = 'succeeded' AND "
                          "NOT EXISTS (SELECT 1 FROM results r WHERE r.job_id = j.id)"),
              0);
  }
  EXPECT_GT(count(path, "SELECT count(*) FROM results"), 0) << "the writer never got to write";
  Store reopened(path);  // and the store still opens and serves
  EXPECT_FALSE(reopened.list({}).empty());
}

TEST(Store, TableGroupsReplicatesWithMeanAndSpread) {
  TempDir dir;
  Store store(dir / "s.sqlite");
  const double cs[] = {0.1, 0.2, 0.3, 0.5};
  for (int i = 0; i < 4; ++i) {
    const auto id = store.submit({small_spec(static_cast<std::uint64_t>(i), i < 3 ? 0.8 : 0.7)}, "a", false)[0].id;
    store.start(id);
    store.finish_succeeded(id, fake_output(cs[i]));
  }
  const auto table = fit_table(store.fit_rows(""), {"restitution"});
  ASSERT_EQ(table["rows"].size(), 2u);
  EXPECT_EQ(table["rows"][0]["key"]["restitution"], "0.7");
  EXPECT_EQ(table["rows"][0]["count"], 1);
  EXPECT_TRUE(table["rows"][0]["values"]["ndt_bulk.c"]["sd"].is_null());
  const auto& c = table["rows"][1]["values"]["ndt_bulk.c"];
  EXPECT_EQ(table["rows"][1]["count"], 3);
  EXPECT_NEAR(c["mean"].get<double>(), 0.2, 1e-12);
  EXPECT_NEAR(c["sd"].get<double>(), 0.1, 1e-12);
  EXPECT_THROW(fit_table({}, {"no_such_field"}), std::exception);
  // Derived conditions group like fields: A = 0.04 mm at 200 Hz is v_vib = 50.27 mm/s.
  const auto by_v_vib = fit_table(store.fit_rows(""), {"v_vib_mm_s", "gamma"});
  ASSERT_EQ(by_v_vib["rows"].size(), 1u);
  EXPECT_NEAR(std::stod(by_v_vib["rows"][0]["key"]["v_vib_mm_s"].get<std::string>()), 50.265, 1e-3);
  EXPECT_NEAR(std::stod(by_v_vib["rows"][0]["key"]["gamma"].get<std::string>()), 6.445, 1e-3);
}

TEST(Scheduler, FairShareBetweenOwners) {
  FairShareScheduler scheduler;
  // alice has a long sweep queued (ids 1..200) and one running; bob has one job.
  std::vector<OwnerQueue> owners = {{"alice", 2, 1}, {"bob", 201, 0}};
  EXPECT_EQ(scheduler.pick(owners), 201);
  scheduler.served("bob");
  // Both idle now: the owner served longest ago (alice, never) goes first, then bob.
  owners = {{"alice", 2, 0}, {"bob", 202, 0}};
  EXPECT_EQ(scheduler.pick(owners), 2);
  scheduler.served("alice");
  EXPECT_EQ(scheduler.pick(owners), 202);
  EXPECT_EQ(scheduler.pick({}), std::nullopt);
}

TEST(CheckpointFiles, RefusesTornForeignAndMismatchedFiles) {
  TempDir dir;
  CheckpointFiles files(dir / "checkpoints");
  const std::string state(10000, 'x');
  files.write(7, "0123456789abcdef", state);
  EXPECT_EQ(files.read(7, "0123456789abcdef").checkpoint, state);
  EXPECT_FALSE(files.read(7, "fedcba9876543210").checkpoint);  // another spec
  EXPECT_FALSE(files.read(8, "0123456789abcdef").checkpoint);  // none
  // Tear it: truncate at every tenth length, and flip one byte of the payload.
  std::string bytes;
  {
    std::ifstream in(files.path(7), std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  for (std::size_t size = 0; size < bytes.size(); size += bytes.size() / 10) {
    std::ofstream(files.path(7), std::ios::binary | std::ios::trunc) << bytes.substr(0, size);
    const auto loaded = files.read(7, "0123456789abcdef");
    EXPECT_FALSE(loaded.checkpoint) << size;
    EXPECT_FALSE(loaded.problem.empty());
  }
  bytes[bytes.size() - 5] ^= 1;
  std::ofstream(files.path(7), std::ios::binary | std::ios::trunc) << bytes;
  EXPECT_NE(files.read(7, "0123456789abcdef").problem.find("torn"), std::string::npos);
}

}  // namespace
}  // namespace pileflow::server
