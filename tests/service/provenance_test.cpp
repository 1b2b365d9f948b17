// Provenance: both binaries say which build they are, every stored result records the build
// that computed it, and the identical-spec cache keys on the physics version: a store from
// before provenance (schema 1) migrates, keeps its results queryable, and a submit of one of
// their specs runs anew and says why.
#include <gtest/gtest.h>

#include "core/job/run.h"
#include "core/job/spec.h"
#include "core/util/build_info.h"
#include "server/schema.h"
#include "server/sqlite.h"
#include "server/store.h"
#include "tests/service/harness.h"

namespace pileflow::server {
namespace {

using pileflow::testing::TempDir;
using pileflow::testing::tiny_spec;

std::int64_t count_rows(const std::filesystem::path& path, const std::string& sql) {
  Database db(path.string());
  auto statement = db.prepare(sql);
  statement.step();
  return statement.column_int(0);
}

TEST(Provenance, BothBinariesPrintTheirVersion) {
  const util::BuildInfo& build = util::build_info();
  for (const char* binary : {"pileflowd", "pileflow"}) {
    SCOPED_TRACE(binary);
    const auto r = pileflow::testing::run_program(pileflow::testing::build_path(binary), {"--version"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find(std::string(binary) + " " + build.version + "\n"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("revision: " + build.revision), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("compiler: " + build.compiler), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("flags: " + build.flags), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("physics version: " + std::to_string(util::kPhysicsVersion)), std::string::npos) << r.out;
  }
  EXPECT_FALSE(build.revision.empty());
  EXPECT_FALSE(build.compiler.empty());
}


std::int64_t run_to_success(Store& store, const proto::JobSpec& spec, bool force) {
  const auto outcome = store.submit({spec}, "alice", force);
  const auto id = outcome.at(0).id;
  EXPECT_FALSE(outcome[0].existed);
  EXPECT_TRUE(store.start(id));
  store.finish_succeeded(id, job::run(spec, {}, {}));
  return id;
}

// Turns a current store back into the layout of schema 1: results without the provenance
// columns, result blobs without provenance, no submit_requests table, measurements without
// the two schema-4 columns, no scalars table (schema 5), user_version 1.
void downgrade_to_schema_1(const std::filesystem::path& path) {
  Database db(path.string());
  std::vector<std::pair<std::int64_t, std::string>> blobs;
  {
    auto select = db.prepare("SELECT job_id, result FROM results");
    while (select.step()) {
      proto::Result result;
      ASSERT_TRUE(result.ParseFromString(select.column_blob(1)));
      result.clear_provenance();
      blobs.emplace_back(select.column_int(0), result.SerializeAsString());
    }
  }
  for (const auto& [id, bytes] : blobs) {
    auto update = db.prepare("UPDATE results SET result = ? WHERE job_id = ?");
    update.bind_blob(1, bytes).bind(2, id);
    update.run();
  }
  for (const char* column : {"physics_version", "pileflow_version", "revision", "compiler", "flags"}) {
    db.exec(std::string("ALTER TABLE results DROP COLUMN ") + column);
  }
  db.exec("DROP TABLE submit_requests");  // schema 3
  for (const char* column : {"v_t0_err_mm_s", "slope_window_lowest_h_mm"}) {  // schema 4
    db.exec(std::string("ALTER TABLE measurements DROP COLUMN ") + column);
  }
  db.exec("DROP TABLE scalars");  // schema 5
  db.exec("PRAGMA user_version = 1");
}

TEST(Provenance, StoredWithEveryResult) {
  TempDir dir;
  Store store(dir / "s.sqlite");
  const auto id = run_to_success(store, tiny_spec(), false);
  const auto job = store.job(id, true);
  ASSERT_TRUE(job && job->has_result());
  const auto& p = job->result().provenance();
  EXPECT_EQ(p.version(), util::build_info().version);
  EXPECT_EQ(p.revision(), util::build_info().revision);
  EXPECT_EQ(p.compiler(), util::build_info().compiler);
  EXPECT_EQ(p.flags(), util::build_info().flags);
  EXPECT_EQ(p.physics_version(), static_cast<std::uint32_t>(util::kPhysicsVersion));
  // The cache returns it while the physics version is the same.
  const auto again = store.submit({tiny_spec()}, "bob", false);
  EXPECT_TRUE(again[0].existed);
  EXPECT_EQ(again[0].id, id);
  EXPECT_TRUE(again[0].note.empty());
}

TEST(Provenance, StoreOfSchema1MigratesAndItsResultsRunAnewButStayQueryable) {
  TempDir dir;
  const auto path = dir / "s.sqlite";
  std::int64_t old_id = 0;
  std::string old_hash;
  {
    Store store(path);
    old_id = run_to_success(store, tiny_spec(), false);
    old_hash = store.job(old_id, true)->result().state_hash();
  }
  downgrade_to_schema_1(path);
  ASSERT_EQ(count_rows(path, "PRAGMA user_version"), 1);

  Store store(path);
  EXPECT_EQ(store.schema_version(), latest_schema_version());
  EXPECT_EQ(store.integrity_check(), "ok");
  // The old result is still there, with no provenance (physics version 0).
  const auto old_job = store.job(old_id, true);
  ASSERT_TRUE(old_job && old_job->has_result());
  EXPECT_EQ(old_job->state(), "succeeded");
  EXPECT_EQ(old_job->result().state_hash(), old_hash);
  EXPECT_EQ(old_job->result().provenance().physics_version(), 0U);
  EXPECT_FALSE(store.files(old_id).empty());
  EXPECT_EQ(count_rows(path, "SELECT physics_version FROM results WHERE job_id = " + std::to_string(old_id)), 0);

  // Submitting its spec again runs anew and says why.
  const auto outcome = store.submit({tiny_spec()}, "alice", false);
  EXPECT_FALSE(outcome[0].existed);
  EXPECT_NE(outcome[0].id, old_id);
  EXPECT_NE(outcome[0].note.find("job " + std::to_string(old_id) + " has this spec's result from physics version 0"),
            std::string::npos)
      << outcome[0].note;
  EXPECT_NE(outcome[0].note.find("runs anew"), std::string::npos) << outcome[0].note;
  ASSERT_TRUE(store.start(outcome[0].id));
  store.finish_succeeded(outcome[0].id, job::run(tiny_spec(), {}, {}));
  // The same code computes the same bits (the physics did not change here): the new result
  // equals the old one, and now the cache returns the new job.
  EXPECT_EQ(store.job(outcome[0].id, true)->result().state_hash(), old_hash);
  const auto cached = store.submit({tiny_spec()}, "alice", false);
  EXPECT_TRUE(cached[0].existed);
  EXPECT_EQ(cached[0].id, outcome[0].id);
  EXPECT_TRUE(store.job(old_id, true)->has_result());
}

}  // namespace
}  // namespace pileflow::server
