// kill -9 at random moments (the short version of bench/soak_kill9.sh): a sweep of small 2D
// and 3D jobs, checkpoints every 0.3 s, the daemon killed 10 times at random moments and
// restarted each time. Every job must succeed once, nothing lost or stored twice, the store
// intact, and every state_hash and fits.json equal to an uninterrupted run of the same spec
// (job::run in this process).
#include <cstdio>
#include <fstream>
#include <iterator>
#include <random>
#include <set>
#include <thread>

#include <gtest/gtest.h>

#include <google/protobuf/util/json_util.h>

#include "core/job/run.h"
#include "core/job/spec.h"
#include "server/sqlite.h"
#include "tests/service/harness.h"

namespace pileflow::testing {
namespace {

std::int64_t scalar(const std::filesystem::path& database, const std::string& sql) {
  server::Database db(database.string());
  auto statement = db.prepare(sql);
  statement.step();
  return statement.column_int(0);
}

TEST(Soak, TenRandomKill9sLoseNothing) {
  TempDir dir;
  Daemon daemon(dir, {"--workers", "2"});
  const auto sweep2d = daemon.client_json({"sweep", "--preset", "small-2d", "--set", "seed=1,2,3", "--set",
                                           "duration_s=0.6", "--set", "checkpoint_every_s=0.3"});
  const auto sweep3d = daemon.client_json({"sweep", "--preset", "small-3d", "--set", "seed=1", "--set",
                                           "duration_s=0.05", "--set", "checkpoint_every_s=0.3"});
  std::vector<std::int64_t> ids;
  for (const auto& s : {sweep2d, sweep3d}) {
    for (const auto& id : s["ids"]) ids.push_back(id.get<std::int64_t>());
  }
  ASSERT_EQ(ids.size(), 4U);

  // Fixed seed: the same kill moments each run, spread from 0.1 s to 1.2 s after a start.
  std::mt19937 rng(12);
  std::uniform_int_distribution<int> delay_ms(100, 1200);
  int kills_with_running_jobs = 0;
  for (int kill = 0; kill < 10; ++kill) {
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    daemon.kill9();
    kills_with_running_jobs += scalar(daemon.database(), "SELECT count(*) FROM jobs WHERE state = 'running'") > 0;
    ASSERT_EQ(integrity_check(daemon.database()), "ok") << "after kill " << kill + 1;
    daemon.restart();
  }
  for (const auto id : ids) EXPECT_EQ(wait_for_job(daemon, id, std::chrono::seconds(900))["state"], "succeeded");
  EXPECT_EQ(daemon.terminate(), 0);
  EXPECT_GT(kills_with_running_jobs, 0) << "no kill hit a running job";
  std::printf("10 kills, %d with jobs running; %lld attempts for 4 jobs\n", kills_with_running_jobs,
              static_cast<long long>(scalar(daemon.database(), "SELECT sum(attempts) FROM jobs")));

  // Nothing lost, nothing stored twice.
  EXPECT_EQ(scalar(daemon.database(), "SELECT count(*) FROM jobs"), 4);
  EXPECT_EQ(scalar(daemon.database(), "SELECT count(DISTINCT spec_hash) FROM jobs"), 4);
  EXPECT_EQ(scalar(daemon.database(), "SELECT count(*) FROM results"), 4);
  EXPECT_EQ(scalar(daemon.database(), "SELECT count(*) FROM jobs WHERE state = 'succeeded'"), 4);
  EXPECT_EQ(integrity_check(daemon.database()), "ok");

  daemon.restart();
  for (const auto id : ids) {
    const auto shown = daemon.client_json({"show", std::to_string(id)});
    proto::JobSpec spec;
    ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(shown["spec"].dump(), &spec).ok());
    const job::Output reference = job::run(spec, {}, {});
    SCOPED_TRACE("job " + std::to_string(id) + ", attempts " + std::to_string(shown["attempts"].get<int>()));
    EXPECT_EQ(shown["state_hash"], reference.result.state_hash());
    const auto exported = daemon.client({"export", std::to_string(id), "--out", (dir / std::to_string(id)).string()});
    ASSERT_EQ(exported.exit_code, 0) << exported.err;
    std::ifstream fits(dir / std::to_string(id) / "fits.json");
    const std::string stored((std::istreambuf_iterator<char>(fits)), std::istreambuf_iterator<char>());
    EXPECT_EQ(stored, reference.files.at("fits.json"));
  }
  EXPECT_EQ(daemon.terminate(), 0);
}

}  // namespace
}  // namespace pileflow::testing
