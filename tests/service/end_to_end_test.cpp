// submit -> watch -> results -> table -> export -> plot against a real pileflowd, in 2D and
// 3D; identical specs; sweeps; fair share.
#include <sys/resource.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/util/build_info.h"
#include "tests/service/harness.h"

namespace pileflow::testing {
namespace {

// plots: how many PNGs `plot ID` must draw (a very short 3D run has too few measurements
// for the slope plots, but always has profiles).
void end_to_end(const std::string& preset, const std::string& duration, std::size_t plots) {
  TempDir dir;
  Daemon daemon(dir);
  const auto submitted = daemon.client_json({"submit", "--preset", preset, "--set", "duration_s=" + duration});
  const std::int64_t id = submitted["id"];
  EXPECT_EQ(submitted["existed"], false);

  const auto watched = daemon.client({"watch", std::to_string(id), "--max-wait", "600"});
  EXPECT_EQ(watched.exit_code, 0) << watched.err;
  EXPECT_NE(watched.out.find("100.0% succeeded"), std::string::npos) << watched.out;
  EXPECT_NE(watched.out.find("settled"), std::string::npos) << watched.out;

  const auto job = daemon.client_json({"show", std::to_string(id)});
  EXPECT_EQ(job["state"], "succeeded");
  EXPECT_EQ(job["error"], "");
  EXPECT_DOUBLE_EQ(job["progress"].get<double>(), 1.0);
  EXPECT_EQ(job["state_hash"].get<std::string>().size(), 16u);
  for (const char* fit : {"ndt_bulk", "ndt_bulk_mu_fixed", "ndt_surface", "layer"}) EXPECT_TRUE(job["fits"].contains(fit)) << fit;
  // Provenance: the build that computed it (this one), in show and in export.
  const util::BuildInfo& build = util::build_info();
  EXPECT_EQ(job["provenance"]["version"], build.version) << job.dump();
  EXPECT_EQ(job["provenance"]["revision"], build.revision);
  EXPECT_EQ(job["provenance"]["compiler"], build.compiler);
  EXPECT_EQ(job["provenance"]["flags"], build.flags);
  EXPECT_EQ(job["provenance"]["physics_version"], util::kPhysicsVersion);
  const auto shown = daemon.client({"show", std::to_string(id)});
  EXPECT_NE(shown.out.find("computed by pileflow " + build.version + " (revision " + build.revision), std::string::npos)
      << shown.out;

  const auto events = daemon.client_json({"events", std::to_string(id)});
  std::set<std::string> kinds;
  for (const auto& e : events) kinds.insert(e["kind"].get<std::string>());
  for (const char* kind : {"state", "settled", "ramp_done"}) EXPECT_TRUE(kinds.count(kind)) << kind;

  // --follow on a finished job prints the whole log, one JSON object a line, and stops.
  const auto followed = daemon.client({"events", std::to_string(id), "--follow", "--json"});
  EXPECT_EQ(followed.exit_code, 0) << followed.err;
  EXPECT_EQ(static_cast<std::size_t>(std::count(followed.out.begin(), followed.out.end(), '\n')), events.size());

  const auto table = daemon.client_json({"table", "--by", "dimension,restitution"});
  ASSERT_EQ(table["rows"].size(), 1u);
  EXPECT_EQ(table["rows"][0]["count"], 1);
  EXPECT_TRUE(table["rows"][0]["values"].contains("repose_slope"));
  const auto human = daemon.client({"table", "--by", "restitution"});
  EXPECT_EQ(human.exit_code, 0);
  EXPECT_NE(human.out.find("restitution"), std::string::npos);

  const auto exported = daemon.client_json({"export", std::to_string(id), "--out", (dir / "export").string()});
  for (const char* file : {"measurements.csv", "profiles.csv", "velocity_profiles.csv", "fits.json", "job.json",
                           "summary.json", "provenance.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / "export" / file)) << file;
  }
  {
    std::ifstream provenance(dir / "export" / "provenance.json");
    EXPECT_EQ(nlohmann::json::parse(provenance), job["provenance"]);
  }
  const auto plotted = daemon.client({"plot", std::to_string(id), "--out", (dir / "plots").string(), "--json"});
  ASSERT_EQ(plotted.exit_code, 0) << plotted.err;
  // One parsed copy: a range-for over a member of the temporary json() would dangle.
  const nlohmann::json drawn = plotted.json();
  for (const auto& png : drawn["png"]) {
    EXPECT_GT(std::filesystem::file_size(png.get<std::string>()), 1000u) << png;
  }
  // Every plot is drawn or named as skipped with its reason (too few points and no fit).
  for (const auto& skipped : drawn["skipped"]) EXPECT_FALSE(skipped["why"].get<std::string>().empty());
  EXPECT_GE(drawn["png"].size() + drawn["skipped"].size(), plots) << plotted.out;
  EXPECT_EQ(plotted.err, "") << "gnuplot's own messages stay in plot.log";
  // PILEFLOW_TEST_PLOTS=DIR keeps the PNGs (DIR/PRESET/) to look at them.
  if (const char* keep = std::getenv("PILEFLOW_TEST_PLOTS"); keep != nullptr && *keep != '\0') {
    const auto kept = std::filesystem::path(keep) / preset;
    std::filesystem::create_directories(kept);
    for (const auto& png : drawn["png"]) {
      const std::filesystem::path from = png.get<std::string>();
      std::filesystem::copy_file(from, kept / from.filename(), std::filesystem::copy_options::overwrite_existing);
    }
  }
  EXPECT_TRUE(std::filesystem::exists(dir / "plots" / "profiles.png"));
  const auto table_plot = daemon.client({"plot", "--table", "--by", "restitution", "--value", "repose_slope", "--out",
                                         (dir / "table").string()});
  EXPECT_EQ(table_plot.exit_code, 0) << table_plot.err;
  if (const char* keep = std::getenv("PILEFLOW_TEST_PLOTS"); keep != nullptr && *keep != '\0') {
    for (const auto& entry : std::filesystem::directory_iterator(dir / "table")) {
      if (entry.path().extension() == ".png") {
        std::filesystem::copy_file(entry.path(), std::filesystem::path(keep) / preset / entry.path().filename(),
                                   std::filesystem::copy_options::overwrite_existing);
      }
    }
  }
  EXPECT_EQ(daemon.terminate(), 0);
  EXPECT_EQ(integrity_check(daemon.database()), "ok");
}

TEST(Service, EndToEnd2D) { end_to_end("small-2d", "0.3", 5); }

TEST(Service, EndToEnd3D) { end_to_end("small-3d", "0.05", 1); }

// A sector job through the daemon: it succeeds (the daemon writes no LAMMPS files for it,
// LAMMPS having no periodic sector) and its spec keeps the sector.
TEST(Service, SectorJobRunsThroughTheDaemon) {
  TempDir dir;
  Daemon daemon(dir);
  const auto submitted = daemon.client_json({"submit", "--preset", "small-3d", "--set", "disk_radius_mm=8", "--set",
                                             "sector_deg=90", "--set", "duration_s=0.02", "--set", "settle_max_s=0.2"});
  const std::string id = std::to_string(submitted["id"].get<std::int64_t>());
  const auto watched = daemon.client({"watch", id, "--max-wait", "600"});
  EXPECT_NE(watched.out.find("succeeded"), std::string::npos) << watched.out << watched.err;
  const auto job = daemon.client_json({"show", id});
  EXPECT_EQ(job["state"], "succeeded") << job.dump();
  EXPECT_EQ(job["spec"]["sector_deg"], 90.0) << job.dump();
}

// The main thread's name in nice_by_thread_name: the request loop runs there. Named by its
// thread id, not its comm, since other threads may share the process's name (ThreadSanitizer's
// own background thread does).
constexpr const char* kMainThread = "<main>";

// Each thread of a running daemon: its name (comm, or kMainThread) and nice value.
std::map<std::string, std::vector<int>> nice_by_thread_name(pid_t pid) {
  std::map<std::string, std::vector<int>> found;
  for (const auto& task : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string name;
    std::getline(comm, name);
    const auto tid = static_cast<id_t>(std::stol(task.path().filename().string()));
    if (tid == static_cast<id_t>(pid)) name = kMainThread;
    errno = 0;
    const int nice = ::getpriority(PRIO_PROCESS, tid);
    EXPECT_EQ(errno, 0) << task.path();
    found[name].push_back(nice);
  }
  return found;
}

// The request loop and libzmq's I/O thread run --request-nice N (default 19) below the job
// threads (nice values add, up to 19), which keep the daemon's own priority; outside 0-19
// is refused by name.
TEST(Service, RequestLoopRunsBelowTheJobs) {
  const int own = ::getpriority(PRIO_PROCESS, 0);
  ASSERT_LT(own, 19) << "the test needs room below its own nice value";
  {
    TempDir dir;
    Daemon daemon(dir, {"--workers", "2", "--threads-per-job", "2"});
    const auto threads = nice_by_thread_name(daemon.pid());
    ASSERT_TRUE(threads.count("pileflow-job")) << "no job thread";
    EXPECT_EQ(threads.at("pileflow-job"), (std::vector<int>{own, own}));
    ASSERT_TRUE(threads.count(kMainThread));
    EXPECT_EQ(threads.at(kMainThread), std::vector<int>{std::min(own + 19, 19)}) << "the request loop (main thread)";
    ASSERT_TRUE(threads.count("ZMQbg/IO/0")) << "libzmq's I/O thread";
    EXPECT_EQ(threads.at("ZMQbg/IO/0"), std::vector<int>{std::min(own + 19, 19)});
    // A two-thread job (demo-2d: large enough to be threaded): its second thread is started
    // by a job thread and keeps the jobs' priority (Linux threads inherit the name and nice
    // value of the thread that starts them). Watched until it appears, then cancelled.
    const auto submitted = daemon.client_json({"submit", "--preset", "demo-2d"});
    const std::string id = std::to_string(submitted["id"].get<std::int64_t>());
    std::map<std::string, std::vector<int>> running;
    for (int k = 0; k < 600; ++k) {
      running = nice_by_thread_name(daemon.pid());
      if (running.count("pileflow-job") && running.at("pileflow-job").size() >= 3) break;
      std::this_thread::sleep_for(100ms);
    }
    ASSERT_GE(running["pileflow-job"].size(), 3u) << "the job's second thread never started";
    for (int nice : running.at("pileflow-job")) EXPECT_EQ(nice, own);
    EXPECT_EQ(running.at(kMainThread), std::vector<int>{std::min(own + 19, 19)});
    EXPECT_EQ(daemon.client({"cancel", id}).exit_code, 0);
  }
  {
    TempDir dir;
    Daemon daemon(dir, {"--workers", "1", "--request-nice", "5"});
    const auto threads = nice_by_thread_name(daemon.pid());
    EXPECT_EQ(threads.at(kMainThread), std::vector<int>{std::min(own + 5, 19)});
    EXPECT_EQ(threads.at("pileflow-job"), std::vector<int>{own});
  }
  TempDir dir;
  const auto refused = run_program(build_path("pileflowd"), {"--db", (dir / "s.sqlite").string(),
                                                             "--endpoint", "tcp://127.0.0.1:1", "--request-nice", "20"});
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.err.find("--request-nice must be 0 (the jobs' priority) to 19, not 20"), std::string::npos)
      << refused.err;
}

TEST(Service, IdenticalSpecAndSweepAndFairShare) {
  TempDir dir;
  Daemon daemon(dir, {"--workers", "1"});
  const std::map<std::string, std::string> alice = {{"PILEFLOW_USER", "alice"}};
  const std::map<std::string, std::string> bob = {{"PILEFLOW_USER", "bob"}};
  // alice's sweep: 3 restitutions x 2 amplitudes x 2 replicates = 12 jobs.
  const auto sweep = daemon.client_json({"sweep", "--preset", "small-2d", "--set", "duration_s=0.05", "--set",
                                         "restitution=0.7,0.8,0.9", "--set", "amplitude_mm=0.02:0.03:0.01",
                                         "--replicates", "2"},
                                        alice);
  ASSERT_EQ(sweep["count"], 12);
  std::set<std::string> seen;
  for (const auto& id : sweep["ids"]) {
    const auto job = daemon.client_json({"show", std::to_string(id.get<std::int64_t>())});
    const auto& spec = job["spec"];
    seen.insert(std::to_string(spec["restitution"].get<double>()) + "/" +
                std::to_string(spec["amplitude_mm"].get<double>()) + "/" + spec["seed"].dump());  // uint64 is a JSON string
    EXPECT_EQ(job["owner"], "alice");
  }
  EXPECT_EQ(seen.size(), 12u);
  // The same sweep again: all twelve are recognised.
  const auto again = daemon.client_json({"sweep", "--preset", "small-2d", "--set", "duration_s=0.05", "--set",
                                         "restitution=0.7,0.8,0.9", "--set", "amplitude_mm=0.02:0.03:0.01",
                                         "--replicates", "2"},
                                        bob);
  EXPECT_EQ(again["ids"], sweep["ids"]);
  for (const auto& existed : again["existed"]) EXPECT_TRUE(existed.get<bool>());
  // One identical submit, and a forced one.
  const auto one = daemon.client_json({"submit", "--preset", "small-2d", "--set", "duration_s=0.05", "--set",
                                       "restitution=0.7", "--set", "amplitude_mm=0.02"},
                                      alice);
  EXPECT_TRUE(one["existed"].get<bool>());
  EXPECT_EQ(one["id"], sweep["ids"][0]);

  // The same spec as a JSON file (as `show --json` prints it) is the same job.
  {
    const auto shown = daemon.client_json({"show", std::to_string(one["id"].get<std::int64_t>())});
    std::ofstream(dir / "spec.json") << shown["spec"].dump();
    const auto from_file = daemon.client_json({"submit", "--spec", (dir / "spec.json").string()}, bob);
    EXPECT_TRUE(from_file["existed"].get<bool>());
    EXPECT_EQ(from_file["id"], one["id"]);
  }
  // bob's single job is served right after alice's current one, not after her sweep.
  const auto bobs = daemon.client_json({"submit", "--preset", "small-2d", "--set", "duration_s=0.05", "--set", "seed=77"}, bob);
  const std::int64_t bob_id = bobs["id"];
  const auto bob_done = wait_for_job(daemon, bob_id);
  EXPECT_EQ(bob_done["state"], "succeeded");
  // With one worker: between bob's submit and his job's start, at most the alice job that
  // was being taken from the queue as he submitted may start (times from the store, so a
  // slow machine that runs several of alice's jobs before bob submits does not matter).
  const double bob_submitted = bob_done["submitted_unix"], bob_started = bob_done["started_unix"];
  int alice_started_in_between = 0;
  for (const auto& job : daemon.client_json({"ls", "--owner", "alice", "--limit", "100"})) {
    if (job["state"] == "queued") continue;
    const double started = job["started_unix"];
    if (started > bob_submitted && started < bob_started) ++alice_started_in_between;
  }
  EXPECT_LE(alice_started_in_between, 1) << "bob waited behind alice's sweep";
  EXPECT_EQ(daemon.client_json({"ls", "--owner", "bob"}).size(), 1u);
  EXPECT_EQ(daemon.client_json({"ls", "--state", "succeeded"}).size() >= 1u, true);
  for (const auto& id : sweep["ids"]) daemon.client({"cancel", std::to_string(id.get<std::int64_t>())}, alice);
  EXPECT_EQ(daemon.terminate(), 0);
  EXPECT_EQ(integrity_check(daemon.database()), "ok");
}

}  // namespace
}  // namespace pileflow::testing
